"""Constructive vector-field guidance on a planar path (Rezende et al., IEEE T-RO 2022 style).

Inputs: a :class:`PathTable` (the current path densely sampled: points, unit tangents, arc
length; built from NurbsCurve pieces whenever the planner changes the path, at most at the
replanning rate), the aircraft position (north_m, east_m), course and constant airspeed.
Outputs: a :class:`GuidanceCommand` with the field vector Phi (m/s, norm = airspeed), the
commanded course and a turn-rate command saturated at ``airspeed * kappa_max``.
State: none here; the caller keeps the closest-point index hint between calls (50 Hz), and
starts a new path's from ``NEW_PATH_HINT`` (its start: see there).

The field: D = distance to the closest path point p*, N = unit vector towards p*, T = unit
tangent at p*, G = (2/pi) atan(k_f D), H = sqrt(1 - G^2) and Phi = v (G N + a H T), renormalised
to |Phi| = v. ``a`` fades the circulation over the last ``fade_m`` of an open path, so that past
the end the field converges on the end point instead of running along a tangent that no longer
exists. Heading law: psi_r = atan2(Phi_e, Phi_n), omega = psi_r_dot + k_psi wrap(psi_r - psi),
|omega| <= v kappa_max; psi_r_dot is the rate of psi_r along the aircraft's motion (finite
difference over ``dt_ff_s``), the feed-forward that makes curved paths trackable. The paper's
time-varying term vanishes because the path is fixed between replans.

The closest point, the field and the command are computed by the compiled
:mod:`companion.guidance.kernels` on the table's arrays (:meth:`PathTable.arrays`); the
kinematic loop flies its 50 Hz steps between two replans in one call of its ``fly``.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from companion.guidance import kernels as _k

__all__ = [
    "NEW_PATH_HINT",
    "PathTable",
    "GuidanceParams",
    "GuidanceCommand",
    "vector_field",
    "guidance_command",
]

#: The hint of the first closest-point search on a new path: its first segment. A path the
#: planner hands over starts behind the aircraft (the piece cut in that step, or a fresh curve
#: from the aircraft), so the aircraft is taken on along it from there; the search widens
#: (window, then whole table) only when the aircraft is further along it than the window. The
#: globally closest point is not where the aircraft is on a path that comes back near itself:
#: a detour loop whose way back passes the next leg's start put the closest point on that
#: leg, guidance cut the loop there, and the planner (projecting from its cut) rejoined too
#: late to keep separation.
NEW_PATH_HINT = 0


# A piece's samples, kept while the piece lives: a path change re-samples the whole path, and
# its later pieces (the next leg's offline curve, the run-out) are the same objects each time.
_SAMPLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _piece_samples(c: object, spacing_m: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(points (m, 2), derivatives (m, 2)) of one piece every ``spacing_m`` or closer, at
    least 3 samples; None for a piece without positive finite length. Cached per NurbsCurve
    (they are immutable) and spacing."""
    cached = hasattr(c, "derivatives")  # a NurbsCurve: points and tangents in one pass
    if cached:
        hit = _SAMPLES.get(c)
        if hit is not None and hit[0] == spacing_m:
            return hit[1]
    length = float(c.length())
    if not np.isfinite(length) or length <= 1e-9:
        out = None
    else:
        s = np.linspace(0.0, 1.0, max(int(np.ceil(length / spacing_m)) + 1, 3))
        if cached:
            p, d = (np.asarray(x, dtype=float)[:, :2] for x in c.derivatives(s, 1))
        else:
            p = np.asarray(c.evaluate(s), dtype=float)[:, :2]
            d = np.asarray(c.derivative(s, 1), dtype=float)[:, :2]
        out = (p, d)
    if cached:
        _SAMPLES[c] = (spacing_m, out)
    return out


@dataclass(frozen=True)
class PathTable:
    """A path sampled densely: points (M, 2), unit tangents (M, 2), arc length (M,) in m."""

    points_m: np.ndarray
    tangents: np.ndarray
    arc_m: np.ndarray

    @staticmethod
    def from_curves(curves: Sequence[object], spacing_m: float = 2.0) -> PathTable:
        """Sample NurbsCurve-like pieces (``evaluate``, ``derivative``, ``length``; ``derivatives``
        when there is one) end to end."""
        pts, tans = [], []
        for c in curves:
            sampled = _piece_samples(c, spacing_m)
            if sampled is None:
                continue
            p, d = sampled
            if pts:
                p, d = p[1:], d[1:]
            pts.append(p)
            tans.append(d)
        if not pts:
            raise ValueError("PathTable.from_curves: no piece with positive length")
        return PathTable.from_points(np.concatenate(pts), np.concatenate(tans))

    @staticmethod
    def from_points(points_m: np.ndarray, tangents: np.ndarray | None = None) -> PathTable:
        """Build from points (M, 2) (M >= 2); tangents default to finite differences."""
        p = np.asarray(points_m, dtype=float)
        if p.ndim != 2 or p.shape[0] < 2 or p.shape[1] != 2 or not np.all(np.isfinite(p)):
            raise ValueError("PathTable.points_m must be finite, shape (M >= 2, 2)")
        t = np.gradient(p, axis=0) if tangents is None else np.asarray(tangents, dtype=float)
        if t.shape != p.shape:
            raise ValueError(f"PathTable.tangents must have the points' shape {p.shape}")
        p = np.ascontiguousarray(p)
        # unit tangents, degenerate ones filled from the neighbouring segment; arc length
        t, arc, ab, ab2 = _k.table_arrays(p, np.ascontiguousarray(t))
        table = PathTable(p, t, arc)
        object.__setattr__(table, "_seg_cache", (ab, ab2))
        return table

    @property
    def length_m(self) -> float:
        return float(self.arc_m[-1])

    def _segments(self) -> tuple[np.ndarray, np.ndarray]:
        """(segment vectors (M-1, 2), their squared lengths floored at 1e-12), cached."""
        seg = self.__dict__.get("_seg_cache")
        if seg is None:
            ab = self.points_m[1:] - self.points_m[:-1]
            seg = (ab, np.maximum((ab * ab).sum(1), 1e-12))
            object.__setattr__(self, "_seg_cache", seg)
        return seg

    @property
    def curvature_per_m(self) -> np.ndarray:
        """Signed curvature (M,) in 1/m at each point: the rate of the tangent's direction
        (atan2(east, north)) along the arc, central differences of the tangents (exact from a
        NURBS's derivative in :meth:`from_curves`); positive turns clockwise seen from above
        (to the right). Cached."""
        kappa = self.__dict__.get("_kappa_cache")
        if kappa is None:
            theta = np.unwrap(np.arctan2(self.tangents[:, 1], self.tangents[:, 0]))
            kappa = np.zeros(len(theta))
            if len(theta) >= 3:
                ds = np.maximum(self.arc_m[2:] - self.arc_m[:-2], 1e-9)
                kappa[1:-1] = (theta[2:] - theta[:-2]) / ds
            ends = np.maximum(np.diff(self.arc_m)[[0, -1]], 1e-9)
            kappa[0] = (theta[1] - theta[0]) / ends[0]
            kappa[-1] = (theta[-1] - theta[-2]) / ends[1]
            object.__setattr__(self, "_kappa_cache", kappa)
        return kappa

    def at_arc(self, arc_m: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(point (2,), unit tangent (2,), signed curvature 1/m) at arc length ``arc_m``,
        linearly interpolated between samples; clipped to the path's ends."""
        s = float(np.clip(arc_m, 0.0, self.length_m))
        i = int(np.clip(np.searchsorted(self.arc_m, s, side="right") - 1, 0, len(self.arc_m) - 2))
        span = self.arc_m[i + 1] - self.arc_m[i]
        f = 0.0 if span <= 1e-12 else (s - self.arc_m[i]) / span
        point = (1.0 - f) * self.points_m[i] + f * self.points_m[i + 1]
        tan = (1.0 - f) * self.tangents[i] + f * self.tangents[i + 1]
        tan = tan / max(float(np.linalg.norm(tan)), 1e-12)
        kappa = self.curvature_per_m
        return point, tan, float((1.0 - f) * kappa[i] + f * kappa[i + 1])

    def arrays(self) -> tuple[np.ndarray, ...]:
        """(points (M, 2), segment vectors (M - 1, 2), their squared lengths floored at 1e-12,
        unit tangents (M, 2), arc (M,)) as contiguous float64 arrays: what the compiled
        guidance (:mod:`companion.guidance.kernels`) takes. Cached."""
        arrays = self.__dict__.get("_arrays_cache")
        if arrays is None:
            ab, ab2 = self._segments()
            arrays = tuple(
                np.ascontiguousarray(a, dtype=float)
                for a in (self.points_m, ab, ab2, self.tangents, self.arc_m)
            )
            object.__setattr__(self, "_arrays_cache", arrays)
        return arrays

    def closest(self, point_m: np.ndarray, hint: int | None = None, window: int = 30):
        """Closest point on the polyline: (index i of segment start, fraction, point (2,),
        unit tangent (2,), arc_m). With a hint only segments within ``window`` are searched
        (first the nearest ``NEAR_WINDOW`` of them: the aircraft moves a fraction of a segment
        per call; if an edge of that small window wins, the full window; if an edge of that
        wins, the whole table)."""
        q = np.asarray(point_m, dtype=float)
        h = -1 if hint is None else int(hint)
        i, fk, cx, cy, tx, ty, arc = _k.closest(*self.arrays(), float(q[0]), float(q[1]), h, window)
        return i, fk, np.array([cx, cy]), np.array([tx, ty]), arc


@dataclass(frozen=True)
class GuidanceParams:
    """k_f (1/m) convergence gain, k_psi (1/s) course gain, turn limit kappa_max (1/m)."""

    airspeed_m_s: float = 23.0
    kappa_max_per_m: float = 1.0 / 100.0
    k_f_per_m: float = 0.015
    k_psi_per_s: float = 1.5
    fade_m: float = 100.0
    dt_ff_s: float = 0.1
    open_end: bool = True


@dataclass(frozen=True)
class GuidanceCommand:
    field_ne_m_s: np.ndarray  # (2,) Phi, |Phi| = airspeed
    course_rad: float  # commanded course psi_r
    turn_rate_rad_s: float  # saturated at airspeed * kappa_max
    distance_m: float  # D, distance to the path
    arc_m: float  # arc length of the closest point along the path
    index: int  # closest segment (hint for the next call)


def _field(table: PathTable, px: float, py: float, params: GuidanceParams, hint: int | None):
    """Phi / airspeed as scalars (x, y), D, arc of p*, segment index."""
    h = -1 if hint is None else int(hint)
    _, k_f, _, _, fade_m, _, open_end = fly_params(params)
    return _k.field(*table.arrays(), float(px), float(py), k_f, fade_m, open_end, h)


def vector_field(
    table: PathTable, point_m: np.ndarray, params: GuidanceParams, hint: int | None = None
) -> tuple[np.ndarray, float, float, int]:
    """Phi (2,) at ``point_m``; also returns (D, arc of p*, segment index)."""
    p = np.asarray(point_m, dtype=float)
    fx, fy, dist, arc, i = _field(table, float(p[0]), float(p[1]), params, hint)
    v = params.airspeed_m_s
    return np.array([v * fx, v * fy]), dist, arc, i


def guidance_command(
    table: PathTable,
    point_m: np.ndarray,
    course_rad: float,
    params: GuidanceParams,
    hint: int | None = None,
) -> GuidanceCommand:
    """Field, commanded course and saturated turn rate for an aircraft at ``point_m``
    flying ``course_rad`` at the constant airspeed."""
    p = np.asarray(point_m, dtype=float)
    h = -1 if hint is None else int(hint)
    phx, phy, psi_r, omega, dist, arc, i = _k.command(
        *table.arrays(),
        float(p[0]),
        float(p[1]),
        float(course_rad),
        *fly_params(params),
        h,
    )
    return GuidanceCommand(np.array([phx, phy]), psi_r, omega, dist, arc, i)


def fly_params(params: GuidanceParams) -> tuple:
    """The guidance parameters in the order the compiled guidance takes them (airspeed, k_f,
    k_psi, kappa_max, fade_m, dt_ff_s, open_end)."""
    return (
        float(params.airspeed_m_s),
        float(params.k_f_per_m),
        float(params.k_psi_per_s),
        float(params.kappa_max_per_m),
        float(params.fade_m),
        float(params.dt_ff_s),
        bool(params.open_end),
    )
