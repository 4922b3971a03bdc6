"""Constructive vector-field guidance on a planar path (Rezende et al., IEEE T-RO 2022 style).

Inputs: a :class:`PathTable` (the current path densely sampled: points, unit tangents, arc
length; built from NurbsCurve pieces whenever the planner changes the path, at most at the
replanning rate), the aircraft position (north_m, east_m), course and constant airspeed.
Outputs: a :class:`GuidanceCommand` with the field vector Phi (m/s, norm = airspeed), the
commanded course and a turn-rate command saturated at ``airspeed * kappa_max``.
State: none here; the caller keeps the closest-point index hint between calls (50 Hz).

The field: D = distance to the closest path point p*, N = unit vector towards p*, T = unit
tangent at p*, G = (2/pi) atan(k_f D), H = sqrt(1 - G^2) and Phi = v (G N + a H T), renormalised
to |Phi| = v. ``a`` fades the circulation over the last ``fade_m`` of an open path, so that past
the end the field converges on the end point instead of running along a tangent that no longer
exists. Heading law: psi_r = atan2(Phi_e, Phi_n), omega = psi_r_dot + k_psi wrap(psi_r - psi),
|omega| <= v kappa_max; psi_r_dot is the rate of psi_r along the aircraft's motion (finite
difference over ``dt_ff_s``), the feed-forward that makes curved paths trackable. The paper's
time-varying term vanishes because the path is fixed between replans.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["PathTable", "GuidanceParams", "GuidanceCommand", "vector_field", "guidance_command"]


NEAR_WINDOW = 6  # segments each side searched first around the hint (2 m apart: +-12 m)
ROW_CHUNK = 64  # table rows converted to Python floats at a time (PathTable._rows)


def _numpy_calls_libm(*ufuncs: str) -> bool:
    """Whether numpy runs these float64 ufuncs with its baseline loops, which call the C
    library's functions, the ones :mod:`math` calls: then math's scalar result has numpy's
    bits. Not where numpy dispatches them to SIMD code (arctan and arctan2 go to SVML on
    AVX-512 machines), nor where numpy cannot say (numpy < 2)."""
    try:
        from numpy.lib.introspect import opt_func_info
    except ImportError:
        return False
    names = "|".join(ufuncs)
    info = opt_func_info(func_name=f"^({names})$", signature="^float64$")
    loops = [t["current"] for f in info.values() for t in f.values()]
    return len(info) == len(ufuncs) and all(c.startswith("baseline") for c in loops)


# The guidance scalars: math's atan/atan2 where they are numpy's (see above), else numpy's.
# np.hypot stays: math.hypot is CPython's own algorithm and differs in the last bit.
if _numpy_calls_libm("arctan", "arctan2"):
    _atan, _atan2 = math.atan, math.atan2
else:

    def _atan(x: float) -> float:
        return float(np.arctan(x))

    def _atan2(y: float, x: float) -> float:
        return float(np.arctan2(y, x))


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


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
            length = float(c.length())
            if not np.isfinite(length) or length <= 1e-9:
                continue
            s = np.linspace(0.0, 1.0, max(int(np.ceil(length / spacing_m)) + 1, 3))
            if hasattr(c, "derivatives"):  # a NurbsCurve: points and tangents in one pass
                p, d = (np.asarray(x, dtype=float)[:, :2] for x in c.derivatives(s, 1))
            else:
                p = np.asarray(c.evaluate(s), dtype=float)[:, :2]
                d = np.asarray(c.derivative(s, 1), dtype=float)[:, :2]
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
        norm = np.linalg.norm(t, axis=1, keepdims=True)
        t = np.where(norm > 1e-12, t / np.maximum(norm, 1e-12), np.nan)
        # fill degenerate tangents from neighbouring segments
        seg = np.diff(p, axis=0)
        seg_t = seg / np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-12)
        fallback = np.vstack([seg_t, seg_t[-1:]])
        t = np.where(np.isnan(t), fallback, t)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(seg, axis=1))])
        return PathTable(p, t, arc)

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

    def _rows(self, lo: int, hi: int) -> list:
        """Rows lo..hi (inclusive) of the table as Python floats: (x, y, ab_x, ab_y, |ab|^2,
        tangent x, tangent y, arc), ab the segment to the next point (the last point's is 0,
        its |ab|^2 the 1e-12 floor). The per-call closest-point work runs on these scalars,
        cheaper than numpy on a dozen segments. Converted ``ROW_CHUNK`` rows at a time on first
        use and cached: a table lives for a few dozen calls only while replans change the
        path, too short for converting all of it to pay off. Other rows may still be None."""
        rows = self.__dict__.get("_row_cache")
        if rows is None:
            rows = [None] * len(self.arc_m)
            object.__setattr__(self, "_row_cache", rows)
        for start in range(lo - lo % ROW_CHUNK, hi + 1, ROW_CHUNK):
            if rows[start] is None:
                ab, ab2 = self._segments()
                end = min(start + ROW_CHUNK, len(rows))
                n_ab = min(end, len(ab2)) - start
                block = np.zeros((end - start, 8))
                block[:, :2] = self.points_m[start:end]
                block[:n_ab, 2:4] = ab[start : start + n_ab]
                block[:, 4] = 1e-12
                block[:n_ab, 4] = ab2[start : start + n_ab]
                block[:, 5:7] = self.tangents[start:end]
                block[:, 7] = self.arc_m[start:end]
                rows[start:end] = block.tolist()
        return rows

    def closest(self, point_m: np.ndarray, hint: int | None = None, window: int = 30):
        """Closest point on the polyline: (index i of segment start, fraction, point (2,),
        unit tangent (2,), arc_m). With a hint only segments within ``window`` are searched
        (first the nearest ``NEAR_WINDOW`` of them: the aircraft moves a fraction of a segment
        per call; if an edge of that small window wins, the full window, as before)."""
        q = np.asarray(point_m, dtype=float)
        i, fk, cx, cy, tx, ty, arc = self._closest(float(q[0]), float(q[1]), hint, window)
        return i, fk, np.array([cx, cy]), np.array([tx, ty]), arc

    def _closest(self, qx: float, qy: float, hint: int | None, window: int = 30):
        """:meth:`closest` on scalars: (i, fraction, point x, y, unit tangent x, y, arc_m)."""
        n_seg = self.points_m.shape[0] - 1
        if hint is not None and window > NEAR_WINDOW:
            lo, hi = max(0, hint - NEAR_WINDOW), min(n_seg, hint + NEAR_WINDOW)
            if hi > lo:
                k, fk, cx, cy = self._argmin_scalar(qx, qy, lo, hi)
                if not (k == lo and lo > 0 or k == hi - 1 and hi < n_seg):
                    return self._at(k, fk, cx, cy)
        if hint is None:
            lo, hi = 0, n_seg
        else:
            lo, hi = max(0, hint - window), min(n_seg, hint + window)
        k, f, c = self._argmin(np.array([qx, qy]), lo, hi)
        if hint is not None and (k == 0 and lo > 0 or k == hi - lo - 1 and hi < n_seg):
            return self._closest(qx, qy, None)  # the window edge won: search globally
        return self._at(lo + k, float(f[k]), float(c[k, 0]), float(c[k, 1]))

    def _at(self, i: int, fk: float, cx: float, cy: float):
        """:meth:`_closest`'s result for segment ``i`` at fraction ``fk``, closest point (cx,
        cy): the tangent interpolated and normalised, the arc interpolated. On floats, with the
        operations numpy did on (2,) arrays: elementwise IEEE arithmetic gives the same bits,
        and np.linalg.norm is sqrt(t.dot(t)), the dot of two terms the plain sum of the two
        products (OpenBLAS's ddot does not fuse them; checked bit for bit on random pairs)."""
        rows = self._rows(i, i + 1)
        _, _, _, _, _, tx0, ty0, arc0 = rows[i]
        _, _, _, _, _, tx1, ty1, arc1 = rows[i + 1]
        ux = (1.0 - fk) * tx0 + fk * tx1
        uy = (1.0 - fk) * ty0 + fk * ty1
        norm = max(math.sqrt(ux * ux + uy * uy), 1e-12)
        return i, fk, cx, cy, ux / norm, uy / norm, arc0 + fk * (arc1 - arc0)

    def _argmin_scalar(self, qx: float, qy: float, lo: int, hi: int):
        """:meth:`_argmin` over segments [lo, hi) on scalars, the same operations in the same
        order (so the same bits): (segment index, fraction, closest x, closest y)."""
        rows = self._rows(lo, hi - 1)
        best = None
        for j in range(lo, hi):
            ax, ay, bx, by, ab2, _, _, _ = rows[j]
            f = ((qx - ax) * bx + (qy - ay) * by) / ab2
            f = 0.0 if f < 0.0 else (1.0 if f > 1.0 else f)
            cx = ax + f * bx
            cy = ay + f * by
            dx, dy = cx - qx, cy - qy
            d2 = dx * dx + dy * dy
            if best is None or d2 < best[0]:
                best = (d2, j, f, cx, cy)
        return best[1], best[2], best[3], best[4]

    def _argmin(self, q: np.ndarray, lo: int, hi: int):
        ab_all, ab2_all = self._segments()
        a = self.points_m[lo:hi]
        ab = ab_all[lo:hi]
        f = ((q - a) * ab).sum(1) / ab2_all[lo:hi]
        np.clip(f, 0.0, 1.0, out=f)
        c = a + f[:, None] * ab
        d = c - q
        return int(np.argmin((d * d).sum(1))), f, c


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
    """Phi / airspeed as scalars (x, y), D, arc of p*, segment index, the tangent at p*."""
    i, _, cx, cy, tx, ty, arc = table._closest(px, py, hint)
    dx = cx - px
    dy = cy - py
    dist = float(np.hypot(dx, dy))
    nx, ny = (dx / dist, dy / dist) if dist > 1e-9 else (0.0, 0.0)
    g = (2.0 / math.pi) * _atan(params.k_f_per_m * dist)
    h = math.sqrt(max(1.0 - g * g, 0.0))
    alpha = 1.0
    if params.open_end and params.fade_m > 0:
        alpha = min(max((table.length_m - arc) / params.fade_m, 0.0), 1.0)
    ah = alpha * h
    fx = g * nx + ah * tx
    fy = g * ny + ah * ty
    norm = float(np.hypot(fx, fy))
    if norm < 1e-9:
        return tx, ty, dist, arc, i
    return fx / norm, fy / norm, dist, arc, i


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
    px, py = float(p[0]), float(p[1])
    v = params.airspeed_m_s
    fx, fy, dist, arc, i = _field(table, px, py, params, hint)
    phi = (v * fx, v * fy)
    psi_r = _atan2(phi[1], phi[0])
    lead = v * params.dt_ff_s
    ax = px + lead * math.cos(course_rad)
    ay = py + lead * math.sin(course_rad)
    gx, gy, _, _, _ = _field(table, ax, ay, params, i)
    psi_r_dot = _wrap(_atan2(v * gy, v * gx) - psi_r) / params.dt_ff_s
    omega = psi_r_dot + params.k_psi_per_s * _wrap(psi_r - course_rad)
    limit = v * params.kappa_max_per_m
    omega = float(min(max(omega, -limit), limit))
    return GuidanceCommand(np.array(phi), psi_r, omega, dist, arc, i)
