"""The online planning problem: decision vector Delta-chi, cost and batched constraints.

Inputs: a base NURBS curve (the current path from the cut point to the leg's goal, or an initial
leg path), which of its control points are free, the end poses that fix the collinear end
points, aircraft limits (:class:`PlanningLimits`), no-fly zones (:class:`ZoneSet`) and intruders
(:class:`Intruders`, positions predicted to the time the aircraft is at s = 0). Output: a
:class:`CurveProblem` whose ``evaluate(X (N, D)) -> (f (N,), g (N, 4))`` is the ``fun`` of
``lshade_cop``, ``bounds`` (D, 2), ``x0`` (the base curve) and ``curve(x)`` / ``report(x)``.
State: none after construction (the SampledBasis is precomputed once per problem).

Decision vector (the paper's Delta-chi = [dP, dw, lambda1, lambda2]), D = 3 k + n_lambda:
  - dP (k, 2), metres, added to the k free control points (bounds +/- ``dp_bound_m``);
  - dw (k,), the free weights' log change, w = w_base exp(dw) (bounds +/- ``dw_bound``);
  - lambda1 (m) only when the start handle is free (an initial leg path from a waypoint);
    online the first three control points are fixed: they alone set C(0), C'(0) and C''(0) of
    a clamped curve, so position, tangent and curvature at the cut are preserved exactly;
  - lambda2 (m), the goal handle: P[n-3] = G - lambda2 d, P[n-2] = G - (2/3) lambda2 d.

Cost: f = L + dp_weight * ||dP||_F + zone_buffer_weight * b. L is the polyline length through
the samples (m); the variation norm is in metres too; dp_weight (default 0.1) damps gratuitous
changes and still lets the path drift back to the shortest one once a conflict is gone (a 10 m
change must buy 1 m of length). b (m) is how far the curve comes into a zone's buffer: the
band between the clearance a curve should keep (safe radius + zone margin, 60 m by default)
and the one it must keep (``zone_min_clearance_m``, 25 m), at its deepest sample. The buffer is
a cost, not a constraint: a curve that keeps clear of traffic only by using it is feasible, and
beats every infeasible one, while a curve feasible without it wins unless it is more than
``zone_buffer_weight`` (10) metres longer per metre of buffer the other uses. So the search
gives up the buffer before traffic separation, and the hard clearance (g1) never for either.

Constraints (g <= 0 feasible), each aggregated over samples as the sum of the positive
violations when any sample violates, else the largest (negative) margin:
  g0 curvature: 100 (kappa / kappa_plan - 1) at every sample of the whole curve, kappa_plan =
     kappa_plan_fraction / min_turn_radius (the rest of the turn rate is left to the guidance);
  g1 no-fly: zone_min_clearance_m (25 m; None: safe_radius + zone_margin, no buffer) -
     signed distance, at every sample; a positive aggregate is multiplied by ``zone_weight``
     (default 1000), so that wherever every candidate violates something (best effort) the
     search and the acceptance give up traffic separation before zone clearance: a zone is
     a hard limit, a conflict that cannot be solved is what best effort is for. With the
     plain sum (weight 1) best-effort steps traded metres of zone incursion for metres of VO
     miss distance one for one, and flew into zones (a campaign's only incursions, 63 m
     deep).
  g2 traffic, VO on: for samples with arc length <= airspeed * horizon (s in [0, s_tau]),
     R - d_min of the relative straight-line motion (VO), the intruder predicted (constant
     velocity) to the time t_j the aircraft reaches the sample (arc / airspeed), the ownship
     velocity airspeed * unit tangent. The VO horizon at sample j is clip(tau - t_j,
     vo_min_horizon_s = 5 s, vo_max_horizon_s = 15 s) by default (``vo_remaining_horizon``):
     together the samples check the predicted encounter over [0, tau] plus a look-ahead, and
     the velocity at the cut point (fixed by continuity) is extrapolated 15 s, not tau, so a
     conflict 15-20 s ahead on the current heading is something to turn away from along the
     path rather than an infeasibility of every candidate. (A 10 s cap made the crowded
     closed loops less safe and slower; no cap made most fresh static conflicts infeasible.)
     ``vo_whole_path`` (on by default since 2026-12-24): samples beyond s_tau are checked
     too, with the minimum horizon -- the same one the samples just inside s_tau get, so the
     constraint does not jump where a sample enters the window. Beyond s_tau each sample is
     the ownship at its time on the path against the intruder's constant-velocity
     prediction, extrapolated vo_min_horizon_s along the tangent. Off, the window's edge is
     a cliff: a conflict just past it is invisible, so a curve that will pass an intruder at
     25 m counts as feasible and is kept; it becomes a violation of tens of metres once the
     cut moves the sample inside, when the turn that would have cleared it is no longer
     there, and the next accepted curve pushes it just past the edge again -- a rescue
     search at nearly every replan, and the conflict met late. On, the default model's
     campaigns (1000 encounters each, swerve arm) went from 9 to 4 losses of separation on
     seed 3 and from 4 to 6 on seed 0 (the development seed the other fixes were found
     on), completed 1988 -> 1997 of 2000 missions and ran 1.5x faster (README, "The whole
     path under the VO").
     The paper's literal reading, the full tau from every sample
     (``vo_remaining_horizon=False``), extrapolates each tangent 20 s ahead and rejects most
     ways of passing behind a crossing aircraft (offline runs found no feasible path in
     simple crossing situations), so it is kept only as an option.
     VO off: R - distance to the intruder's current position at every sample (a plain
     replanner's static obstacles).
  g3 length cap (goal pose given): ``length_cap_weight`` (0.1) x (L - L_cap), L_cap =
     ``length_cap_factor`` (1.5) x (|goal - C(0)| + 2 pi min_turn_radius): the way to the goal
     with a full turn, half as long again. Not in the paper. Without it a conflict that no
     candidate can clear (the fixed tangent at the cut already points into the VO) let
     best-effort steps use far-flung control points as levers on the near curve, and the
     accepted curves grew by kilometres per second. The weight keeps a real conflict dominant:
     100 m too long counts as 10 m of VO violation.
  R = safe_radius + vo_margin, or 0.9 x the current distance for an intruder already closer
  than that (best effort: then only "do not close in further" is asked).
Samples: ``samples_per_span`` per non-empty knot span (default 32), uniform in s, for the
curvature (so the sampled maximum is within 1% of the true one, see the tests); every
``geometry_stride``-th of them (default 4, about 20 m apart on a 16-point leg) for the length and
the no-fly distance; about every ``vo_spacing_m`` (40 m) along [0, s_tau] for VO^tau.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from companion.planning.basis import SampledBasis, curvature_from_derivatives
from companion.planning.kernels import basis_band, evaluate_population
from companion.planning.nurbs import NurbsCurve
from companion.planning.zone_kernel import zone_arrays, zone_violation
from mission.zones import ZoneSet

__all__ = ["PlanningLimits", "Intruders", "CurveProblem", "sample_parameters", "traffic_violation"]

N_CONSTRAINTS = 4


@dataclass(frozen=True)
class PlanningLimits:
    """Aircraft and method parameters (SI units). Defaults: the test aircraft."""

    airspeed_m_s: float = 23.0
    min_turn_radius_m: float = 100.0
    safe_radius_m: float = 50.0
    view_range_m: float = 1500.0
    horizon_s: float = 20.0
    kappa_plan_fraction: float = 0.9
    vo_margin_m: float = 25.0
    zone_margin_m: float = 10.0
    use_vo: bool = True
    dp_weight: float = 0.1
    dp_bound_m: float = 400.0
    dw_bound: float = 0.7
    samples_per_span: int = 32
    geometry_stride: int = 4
    vo_spacing_m: float = 40.0
    vo_remaining_horizon: bool = True
    vo_min_horizon_s: float = 5.0
    vo_max_horizon_s: float = 15.0
    vo_whole_path: bool = True
    length_cap_factor: float = 1.5
    length_cap_weight: float = 0.1
    zone_weight: float = 1000.0  # g1 (zones) before g2 (traffic) in best effort
    zone_min_clearance_m: float | None = 25.0  # g1's clearance; the rest of R_safe + zone
    zone_buffer_weight: float = 10.0  # margin is the buffer, a cost (module docstring)

    def __post_init__(self) -> None:
        for name in ("airspeed_m_s", "min_turn_radius_m", "view_range_m", "horizon_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"PlanningLimits.{name} must be finite and > 0, got {v!r}")
        if not 0 < self.kappa_plan_fraction <= 1:
            raise ValueError("PlanningLimits.kappa_plan_fraction must be in (0, 1]")
        if not self.length_cap_factor >= 1.0:
            raise ValueError(
                f"PlanningLimits.length_cap_factor must be >= 1, got {self.length_cap_factor!r}"
            )
        if not (np.isfinite(self.zone_weight) and self.zone_weight >= 1.0):
            raise ValueError(
                f"PlanningLimits.zone_weight must be finite and >= 1, got {self.zone_weight!r}"
            )
        c = self.zone_min_clearance_m
        if c is not None and not (np.isfinite(c) and c >= 0.0):
            raise ValueError(
                f"PlanningLimits.zone_min_clearance_m must be finite and >= 0 or None, got {c!r}"
            )
        if not (np.isfinite(self.zone_buffer_weight) and self.zone_buffer_weight >= 0.0):
            raise ValueError(
                "PlanningLimits.zone_buffer_weight must be finite and >= 0, "
                f"got {self.zone_buffer_weight!r}"
            )
        if not self.length_cap_weight > 0.0:
            raise ValueError(
                f"PlanningLimits.length_cap_weight must be > 0, got {self.length_cap_weight!r}"
            )

    @property
    def kappa_max_per_m(self) -> float:
        return 1.0 / self.min_turn_radius_m

    @property
    def kappa_plan_per_m(self) -> float:
        return self.kappa_plan_fraction / self.min_turn_radius_m

    @property
    def vo_radius_m(self) -> float:
        return self.safe_radius_m + self.vo_margin_m

    @property
    def zone_clearance_m(self) -> float:
        """The clearance from a zone a curve should keep: safe radius + zone margin."""
        return self.safe_radius_m + self.zone_margin_m

    @property
    def zone_hard_clearance_m(self) -> float:
        """The clearance it must keep (g1): ``zone_min_clearance_m``, at most the above."""
        if self.zone_min_clearance_m is None:
            return self.zone_clearance_m
        return min(float(self.zone_min_clearance_m), self.zone_clearance_m)


@dataclass(frozen=True)
class Intruders:
    """Intruders at the time the aircraft is at s = 0: positions (I, 2) m, velocities (I, 2)
    m/s (north, east), protected radii (I,) m."""

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    radius_m: np.ndarray

    @staticmethod
    def empty() -> Intruders:
        return Intruders(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))

    def __len__(self) -> int:
        return int(self.pos_m.shape[0])


def sample_parameters(knots: np.ndarray, per_span: int) -> np.ndarray:
    """Uniform samples in s, ``per_span`` per non-empty knot span, both ends included, (m,)."""
    u = np.unique(np.asarray(knots, dtype=float))
    t = np.linspace(0.0, 1.0, per_span + 1)[:-1]
    s = (u[:-1, None] + t[None, :] * np.diff(u)[:, None]).reshape(-1)
    return np.concatenate([s, [1.0]])


_SPAN_FRACTIONS: dict[int, np.ndarray] = {}


def _span_fractions(per_span: int) -> np.ndarray:
    """``np.linspace(0, 1, per_span + 1)[:-1]`` (what :func:`sample_parameters` spreads over
    each span), computed once per ``per_span``."""
    t = _SPAN_FRACTIONS.get(per_span)
    if t is None:
        t = np.ascontiguousarray(np.linspace(0.0, 1.0, per_span + 1)[:-1])
        t.setflags(write=False)
        _SPAN_FRACTIONS[per_span] = t
    return t


@njit(cache=True)
def _base_geometry(P, w, knots, degree, t, stride):
    """What ``CurveProblem.__init__`` derives from the base curve, the same operations as
    the numpy forms (the tests hold them to each other): ``s`` =
    :func:`sample_parameters` (the knots validated: non-decreasing), the band
    ``basis_band(degree, knots, s, 2)``, the geometry samples (every ``stride``-th and the
    last), the base's points there (``SampledBasis.points``: sum_b N_b w_b P_b / sum_b N_b
    w_b, sums from +0.0 as numpy's) and the polyline arc length through them."""
    nk = knots.shape[0]
    u = np.empty(nk)
    nu = 0
    for i in range(nk):
        if nu == 0 or knots[i] != u[nu - 1]:
            u[nu] = knots[i]
            nu += 1
    per = t.shape[0]
    m = (nu - 1) * per + 1
    s = np.empty(m)
    for i in range(nu - 1):
        du = u[i + 1] - u[i]
        for j in range(per):
            s[i * per + j] = u[i] + t[j] * du
    s[m - 1] = 1.0
    first, band = basis_band(degree, knots, s, 2)
    n_step = (m + stride - 1) // stride
    n_geo = n_step if (m - 1) % stride == 0 else n_step + 1
    geo = np.empty(n_geo, dtype=np.int64)
    for a in range(n_step):
        geo[a] = a * stride
    geo[n_geo - 1] = m - 1
    d = P.shape[1]
    width = band.shape[2]
    pts = np.empty((n_geo, d))
    num = np.empty(d)
    for a in range(n_geo):
        j = geo[a]
        f0 = first[j]
        num[:] = 0.0
        den = 0.0
        for b in range(width):
            hw = band[0, j, b] * w[f0 + b]
            for c in range(d):
                num[c] += hw * P[f0 + b, c]
            den += hw
        for c in range(d):
            pts[a, c] = num[c] / den
    arc = np.empty(n_geo)
    arc[0] = 0.0
    for a in range(1, n_geo):
        q = 0.0
        for c in range(d):
            v = pts[a, c] - pts[a - 1, c]
            q += v * v
        seg = math.sqrt(q)
        arc[a] = seg if a == 1 else arc[a - 1] + seg
    return s, first, band, geo, pts, arc


def traffic_violation(
    pts: np.ndarray, d1: np.ndarray, arc: np.ndarray, intr: Intruders, lim: PlanningLimits
) -> np.ndarray:
    """Traffic violations (N, m, I) in metres at path samples (module docstring, g2).

    ``pts`` (N, m, 2) sample points, ``d1`` (N, m, 2) tangents (any length), ``arc`` (N, m) arc
    length from s = 0. VO on: samples beyond airspeed * horizon get -inf (not checked) unless
    ``vo_whole_path`` (module docstring, g2).
    """
    R = intr.radius_m
    if not lim.use_vo:
        dn = intr.pos_m[:, 0] - pts[:, :, 0, None]
        de = intr.pos_m[:, 1] - pts[:, :, 1, None]
        return R - np.sqrt(dn * dn + de * de)
    pn = pts[:, :, 0, None]
    pe = pts[:, :, 1, None]
    t = (arc / lim.airspeed_m_s)[:, :, None]  # time to reach each sample (N, m, 1)
    dn1 = d1[:, :, 0]
    de1 = d1[:, :, 1]
    scale = lim.airspeed_m_s / np.maximum(np.sqrt(dn1 * dn1 + de1 * de1), 1e-12)
    ivn, ive = intr.vel_m_s[:, 0], intr.vel_m_s[:, 1]
    # relative position (obstacle - ownship) and velocity (ownship - obstacle), (N, m, I)
    px = intr.pos_m[:, 0] + t * ivn - pn
    py = intr.pos_m[:, 1] + t * ive - pe
    vx = (dn1 * scale)[:, :, None] - ivn
    vy = (de1 * scale)[:, :, None] - ive
    vv = vx * vx + vy * vy
    np.maximum(vv, 1e-12, out=vv)
    ts = px * vx
    ts += py * vy
    ts /= vv
    if lim.vo_remaining_horizon:
        h = np.clip(lim.horizon_s - t, lim.vo_min_horizon_s, lim.vo_max_horizon_s)
        np.clip(ts, 0.0, h, out=ts)
    else:
        np.clip(ts, 0.0, lim.horizon_s, out=ts)
    px -= ts * vx
    py -= ts * vy
    px *= px
    py *= py
    px += py
    np.sqrt(px, out=px)
    viol = R - px
    if not (lim.vo_whole_path and lim.vo_remaining_horizon):
        viol[~(arc <= lim.airspeed_m_s * lim.horizon_s)] = -np.inf
    return viol


def _aggregate(v: np.ndarray) -> np.ndarray:
    """(N, ...) violations -> (N,): sum of positives if any, else the max (<= 0); -1 where
    nothing is checked (no samples, or all -inf); +inf where a value is NaN (undefined)."""
    flat = v.reshape(v.shape[0], -1)
    if flat.shape[1] == 0:
        return np.full(v.shape[0], -1.0)
    pos = np.maximum(flat, 0.0).sum(axis=1)
    mx = flat.max(axis=1)
    mx = np.where(np.isfinite(mx), mx, -1.0)
    out = np.where(pos > 0.0, pos, np.minimum(mx, 0.0))
    return np.where(np.isnan(pos), np.inf, out)


@njit(cache=True)
def _decode_kernel(X, P0, w0, free_idx, ew, start, goal):
    """``CurveProblem.decode`` (module docstring): per row the base polygon, the free points
    plus dP and their weights times ``ew`` = exp(dw) (gathered from the base, then written in
    index order, as numpy's fancy ``+=``), then the start and goal handles (``start``,
    ``goal``: has, point (2), direction (2)), P[1] = s + (2/3) lam d, P[2] = s + lam d,
    P[n - 3] = g - lam d, P[n - 2] = g - (2/3) lam d."""
    N = X.shape[0]
    n = P0.shape[0]
    k = free_idx.shape[0]
    P = np.empty((N, n, 2))
    w = np.empty((N, n))
    third2 = 2.0 / 3.0
    for i in range(N):
        for c in range(n):
            P[i, c, 0] = P0[c, 0]
            P[i, c, 1] = P0[c, 1]
            w[i, c] = w0[c]
        for j in range(k):
            c = free_idx[j]
            P[i, c, 0] = P0[c, 0] + X[i, 2 * j]
            P[i, c, 1] = P0[c, 1] + X[i, 2 * j + 1]
            w[i, c] = w0[c] * ew[i, j]
        col = 3 * k
        if start[0] != 0.0:
            lam = X[i, col]
            t = third2 * lam
            for c in range(2):
                P[i, 1, c] = start[1 + c] + t * start[3 + c]
                P[i, 2, c] = start[1 + c] + lam * start[3 + c]
            col += 1
        if goal[0] != 0.0:
            lam = X[i, col]
            t = third2 * lam
            for c in range(2):
                P[i, n - 3, c] = goal[1 + c] - lam * goal[3 + c]
                P[i, n - 2, c] = goal[1 + c] - t * goal[3 + c]
    return P, w


_NO_ZONES = np.empty(0)
_NO_ZONES.setflags(write=False)


@njit(cache=True)
def _assemble_kernel(f, g_kappa, g_zone, g_traffic, length, cap, cap_weight, zone_weight):
    """``CurveProblem._assemble`` (with ``_length_violation``) row by row: the same formulas
    (the zone term weighted where positive, the length cap's term, +inf for NaN or a
    non-finite cost), (f (N,), g (N, 4))."""
    N = f.shape[0]
    f_out = np.empty(N)
    g = np.empty((N, N_CONSTRAINTS))
    capped = math.isfinite(cap)
    zones = g_zone.shape[0] != 0  # empty: no zones, g_zone -1 (_aggregate of nothing)
    for i in range(N):
        gz = g_zone[i] if zones else -1.0
        if zone_weight != 1.0 and gz > 0.0:
            gz = zone_weight * gz
        g_len = -1.0
        if capped:
            g_len = cap_weight * (length[i] - cap)
            if g_len != g_len:
                g_len = np.inf
        g[i, 0] = g_kappa[i]
        g[i, 1] = gz
        g[i, 2] = g_traffic[i]
        g[i, 3] = g_len
        f_out[i] = f[i] if math.isfinite(f[i]) else np.inf
    return f_out, g


class CurveProblem:
    """Batched cost and constraints for variations of one base curve (see module docstring)."""

    def __init__(
        self,
        base: NurbsCurve,
        limits: PlanningLimits,
        *,
        free_idx: np.ndarray | None = None,
        start_pose: tuple[np.ndarray, float] | None = None,
        goal_pose: tuple[np.ndarray, float] | None = None,
        zones: ZoneSet | None = None,
        intruders: Intruders | None = None,
        lam_bounds_m: tuple[float, float] | None = None,
        max_free: int | None = None,
    ) -> None:
        self.base = base
        self.limits = limits
        P = np.ascontiguousarray(np.asarray(base.control_points, dtype=float)[:, :2])
        n = P.shape[0]
        self.n = n
        self.P0 = P
        self.w0 = np.asarray(base.weights, dtype=float)
        self.zones = zones if zones is not None else ZoneSet.from_specs([])
        self.intruders = intruders if intruders is not None else Intruders.empty()
        self.start_pose = start_pose
        self.goal_pose = goal_pose
        lo_fixed = 3
        hi_fixed = n - 3
        if free_idx is None and (max_free is None or (type(max_free) is int and max_free >= 0)):
            # the default, all inside [lo_fixed, hi_fixed): what the general form keeps
            stop = hi_fixed if max_free is None else min(hi_fixed, lo_fixed + max_free)
            free_idx = np.arange(lo_fixed, max(stop, lo_fixed))
        else:
            if free_idx is None:
                free_idx = np.arange(lo_fixed, hi_fixed)
            free_idx = np.asarray(free_idx, dtype=int)
            free_idx = free_idx[(free_idx >= lo_fixed) & (free_idx < hi_fixed)]
            if max_free is not None:
                free_idx = free_idx[:max_free]
        self.free_idx = free_idx
        k = free_idx.size
        self.k = k
        self.has_goal = goal_pose is not None and n >= 6
        self.has_start = start_pose is not None and n >= 6
        span = P[-1] - P[0]
        chord = math.sqrt(span.dot(span))  # np.linalg.norm
        if lam_bounds_m is None:
            lam_bounds_m = (20.0, max(60.0, 0.45 * max(chord, 1.0)))
        dim = 3 * k + self.has_start + self.has_goal
        bounds = np.empty((dim, 2))
        bounds[: 2 * k] = (-limits.dp_bound_m, limits.dp_bound_m)
        bounds[2 * k : 3 * k] = (-limits.dw_bound, limits.dw_bound)
        x0 = np.zeros(dim)
        col = 3 * k
        if self.has_start:
            s_pt, s_yaw = start_pose
            self.d_start = np.array([np.cos(s_yaw), np.sin(s_yaw)])
            self.s_pt = np.asarray(s_pt, dtype=float)[:2]
            lam1 = float((P[2] - self.s_pt).dot(self.d_start))
            bounds[col] = (min(lam_bounds_m[0], lam1), max(lam_bounds_m[1], lam1))
            x0[col] = lam1
            col += 1
        if self.has_goal:
            g_pt, g_yaw = goal_pose
            self.d_goal = np.array([np.cos(g_yaw), np.sin(g_yaw)])
            self.g_pt = np.asarray(g_pt, dtype=float)[:2]
            lam2 = float((self.g_pt - P[n - 3]).dot(self.d_goal))
            bounds[col] = (min(lam_bounds_m[0], lam2), max(lam_bounds_m[1], lam2))
            x0[col] = lam2
        self.bounds = bounds
        self.x0 = x0
        self.dim = dim
        # the samples, the banded basis there, the geometry samples and the base curve's
        # points and arc length at them, in one compiled pass (:func:`_base_geometry`)
        stride = max(1, int(limits.geometry_stride))
        knots = np.ascontiguousarray(base.knots, dtype=float)
        t = _span_fractions(limits.samples_per_span)
        w = np.ascontiguousarray(self.w0)
        s, first, band, geo_idx, pts_geo, arc0 = _base_geometry(
            P, w, knots, int(base.degree), t, stride
        )
        self.s = s
        self.basis = SampledBasis._from_band(base.degree, base.knots, s, first, band)
        self.geo_idx = geo_idx
        self.s_geo = s[geo_idx]
        self.base_points_m = pts_geo
        # VO samples (indices into the geometry samples): those that can lie within s_tau
        # (base arc with a margin), about ``vo_spacing_m`` apart
        s_tau = limits.airspeed_m_s * limits.horizon_s
        m_tau = int(min(arc0.size, arc0.searchsorted(1.2 * s_tau) + 2))
        if limits.vo_whole_path and limits.vo_remaining_horizon:
            m_tau = arc0.size
        spacing = float(arc0[-1]) / (arc0.size - 1)  # (at least two geometry samples)
        step = max(1, round(limits.vo_spacing_m / max(spacing, 1e-9)))
        self.vo_idx = np.arange(0, m_tau, step)
        self.base_arc_m = arc0  # (len(geo_idx),) arc length of the base at the s_geo samples
        self.base_length_m = float(arc0[-1])
        self.length_cap_m = np.inf
        if goal_pose is not None:  # pts_geo[0] is the base's point at s = 0
            to_goal = np.asarray(goal_pose[0], dtype=float)[:2] - pts_geo[0]
            way = math.sqrt(to_goal.dot(to_goal))  # np.linalg.norm
            turn = 2.0 * np.pi * limits.min_turn_radius_m
            self.length_cap_m = limits.length_cap_factor * (way + turn)

    # ------------------------------------------------------------------ decoding
    def decode(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X (N, D) -> control points (N, n, 2), weights (N, n). The free points moved by dP,
        their weights times exp(dw) (numpy's exp), the end handles set from lambda: one
        compiled pass (:func:`_decode_kernel`, the numpy form's operations)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.ndim != 2 or X.shape[1] < self.dim:
            raise ValueError(f"X must have shape (N, {self.dim}), got {X.shape}")
        k = self.k
        ew = np.exp(X[:, 2 * k : 3 * k])
        start, goal = self._end_handles()
        return _decode_kernel(X, self.P0, self._w0c(), self._free64(), ew, start, goal)

    def _end_handles(self) -> tuple[np.ndarray, np.ndarray]:
        """(has, point (2), direction (2)) of the start and goal handles, (5,) each."""
        ends = self.__dict__.get("_ends_cache")
        if ends is None:
            start = np.zeros(5)
            if self.has_start:
                start[:] = (1.0, *self.s_pt, *self.d_start)
            goal = np.zeros(5)
            if self.has_goal:
                goal[:] = (1.0, *self.g_pt, *self.d_goal)
            ends = self.__dict__["_ends_cache"] = (start, goal)
        return ends

    def _w0c(self) -> np.ndarray:
        return np.ascontiguousarray(self.w0)

    def _free64(self) -> np.ndarray:
        return np.ascontiguousarray(self.free_idx, dtype=np.int64)

    def curve(self, x: np.ndarray) -> NurbsCurve:
        P, w = self.decode(np.asarray(x, dtype=float)[None, :])
        return NurbsCurve(P[0], w[0], self.base.degree, self.base.knots)

    # ------------------------------------------------------------------ evaluation
    def _terms(self, X: np.ndarray):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        P, w = self.decode(X)
        pts, d1, d2 = self.basis.evaluate(P, w, check=False)
        lim = self.limits
        kappa = curvature_from_derivatives(d1, d2)  # (N, m), all (dense) samples
        pts = pts[:, self.geo_idx]  # geometry (length, zones, traffic) on every stride-th
        d1 = d1[:, self.geo_idx]
        seg = np.sqrt(((pts[:, 1:] - pts[:, :-1]) ** 2).sum(-1))
        arc = np.concatenate([np.zeros((X.shape[0], 1)), np.cumsum(seg, axis=1)], axis=1)
        length = arc[:, -1]
        dp = X[:, : 2 * self.k]
        f = length + lim.dp_weight * np.sqrt((dp * dp).sum(axis=1))
        g_kappa = 100.0 * (kappa / lim.kappa_plan_per_m - 1.0)
        if len(self.zones):
            g_zone = self._zone_violation(pts)
            f = f + self._buffer_cost(g_zone)
        else:
            g_zone = np.zeros((X.shape[0], 0))
        g_vo = self._traffic(pts, d1, arc)
        return f, g_kappa, g_zone, g_vo, kappa, length

    def _length_violation(self, length: np.ndarray) -> np.ndarray:
        if not np.isfinite(self.length_cap_m):
            return np.full(length.shape, -1.0)
        g = self.limits.length_cap_weight * (length - self.length_cap_m)
        return np.where(np.isnan(g), np.inf, g)

    def _traffic(self, pts: np.ndarray, d1: np.ndarray, arc: np.ndarray) -> np.ndarray:
        if len(self.intruders) == 0:
            return np.zeros((pts.shape[0], 0))
        if not self.limits.use_vo:
            return traffic_violation(pts, d1, arc, self.intruders, self.limits)
        idx = self.vo_idx
        return traffic_violation(pts[:, idx], d1[:, idx], arc[:, idx], self.intruders, self.limits)

    def _kernel_args(self) -> tuple:
        """The arrays :func:`~companion.planning.kernels.evaluate_population` takes besides X,
        built at the first evaluation (many problems are built and never searched)."""
        args = self.__dict__.get("_kernel_cache")
        if args is None:
            lim = self.limits
            first, band = self.basis.band
            start, goal = self._end_handles()
            traffic_idx = self.vo_idx if lim.use_vo else np.arange(self.geo_idx.size)
            params = np.array(
                [
                    lim.airspeed_m_s,
                    lim.kappa_plan_per_m,
                    lim.dp_weight,
                    float(lim.use_vo),
                    lim.horizon_s,
                    float(lim.vo_remaining_horizon),
                    lim.vo_min_horizon_s,
                    lim.vo_max_horizon_s,
                    float(lim.vo_whole_path),
                ]
            )
            intr = self.intruders
            args = (
                self.P0,
                np.ascontiguousarray(self.w0),
                np.ascontiguousarray(self.free_idx, dtype=np.int64),
                start,
                goal,
                first,
                band,
                np.ascontiguousarray(self.geo_idx, dtype=np.int64),
                np.ascontiguousarray(traffic_idx, dtype=np.int64),
                np.ascontiguousarray(intr.pos_m, dtype=float).reshape(-1, 2),
                np.ascontiguousarray(intr.vel_m_s, dtype=float).reshape(-1, 2),
                np.ascontiguousarray(intr.radius_m, dtype=float).reshape(-1),
                params,
            )
            self.__dict__["_kernel_cache"] = args
        return args

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``fun`` for lshade_cop: X (N, D) -> f (N,), g (N, 4) (curvature, zones, traffic,
        length). One compiled pass per population (:mod:`companion.planning.kernels`); the
        no-fly distance in numpy on its geometry points. :meth:`evaluate_numpy` is the same
        in numpy (the reference)."""
        X = np.ascontiguousarray(np.atleast_2d(np.asarray(X, dtype=float)))
        f, gk, gv, length, pts = evaluate_population(X, *self._kernel_args())
        # no zones: g_zone is -1 (nothing checked), which the kernel fills in for an empty gz
        gz = _NO_ZONES
        if len(self.zones):
            per_sample = self._zone_violation(pts)
            f = f + self._buffer_cost(per_sample)
            gz = _aggregate(per_sample)
        lim = self.limits  # _assemble's formulas, in one compiled pass
        cap = float(self.length_cap_m)
        weights = float(lim.length_cap_weight), float(lim.zone_weight)
        return _assemble_kernel(f, gk, gz, gv, length, cap, *weights)

    def evaluate_numpy(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`evaluate` term by term in numpy (reference for the compiled kernel)."""
        f, gk, gz, gv, _, length = self._terms(X)
        return self._assemble(f, _aggregate(gk), _aggregate(gz), _aggregate(gv), length)

    def _assemble(self, f, g_kappa, g_zone, g_traffic, length):
        g_len = self._length_violation(length)
        if self.limits.zone_weight != 1.0:
            g_zone = np.where(g_zone > 0.0, self.limits.zone_weight * g_zone, g_zone)
        g = np.stack([g_kappa, g_zone, g_traffic, g_len], axis=1)
        f = np.where(np.isfinite(f), f, np.inf)
        return f, g

    def _zone_violation(self, pts: np.ndarray) -> np.ndarray:
        """``ZoneSet.violation`` of ``pts`` (..., 2) inflated by the clearance a curve must
        keep (``zone_hard_clearance_m``), compiled (:mod:`companion.planning.zone_kernel`: the
        same bits)."""
        flat = np.ascontiguousarray(pts, dtype=float).reshape(-1, 2)
        inflate = float(self.limits.zone_hard_clearance_m)
        out = zone_violation(flat, inflate, *zone_arrays(self.zones))
        return out.reshape(pts.shape[:-1])

    def _buffer_cost(self, g_zone: np.ndarray) -> np.ndarray:
        """(N, m) per-sample g1 -> (N,) the buffer's cost: ``zone_buffer_weight`` x the depth
        of the deepest sample in the buffer (0 to its width; NaN stays NaN)."""
        lim = self.limits
        width = lim.zone_clearance_m - lim.zone_hard_clearance_m
        if width <= 0.0 or lim.zone_buffer_weight == 0.0 or g_zone.shape[1] == 0:
            return np.zeros(g_zone.shape[0])
        deepest = g_zone.max(axis=1) + width
        return lim.zone_buffer_weight * np.clip(deepest, 0.0, width)

    def report(self, x: np.ndarray) -> dict:
        """Figures for one decision vector: length, max kappa, min zone clearance, violation."""
        f, gk, gz, gv, kappa, length = self._terms(np.asarray(x, dtype=float)[None, :])
        _, g = self.evaluate(np.asarray(x, dtype=float)[None, :])
        return {
            "cost": float(f[0]),
            "length_m": float(length[0]),
            "max_kappa_per_m": float(np.max(kappa[0])),
            "max_zone_violation_m": float(np.max(gz[0])) if gz.size else None,
            "max_traffic_violation_m": float(np.max(gv[0])) if gv.size else None,
            "violation": float(np.maximum(g[0], 0.0).sum()),
            "feasible": bool(np.all(g[0] <= 0.0)),
        }
