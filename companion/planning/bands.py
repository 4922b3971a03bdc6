"""Direction bands: a way out when every variation of the current curve conflicts.

Inputs: the cut point (position, course), the intruders at the cut time (constant velocity),
the :class:`~companion.planning.problem.PlanningLimits` and a look-ahead (s). Output: the
resolution track and how long to hold it (:func:`resolution`), and a curve from the cut that
turns onto that track at the planning curvature, holds it, then turns for the goal
(:func:`band_curve`). Pure functions, vectorised over angles x times x intruders.

The idea is DAIDALUS's (NASA's DO-365 reference detect-and-avoid library): for each track on a
grid (``BAND_STEP_DEG`` apart, both turn directions), predict the ownship turning at
airspeed x kappa_plan onto it and then flying straight, and every intruder at constant
velocity, over the look-ahead; the track conflicts if any predicted separation falls under
the intruder's protected radius (the VO radius). The resolution is the conflict-free track
nearest the current course, ties broken towards a right turn (14 CFR 91.113: head-on, each
turns right); when every track conflicts, the one whose smallest predicted separation is
largest. The optimiser's search around the current curve only explores near it; this is the
wider candidate the planner falls back on (and searches around) when that search stays
infeasible.

No-fly zones (DAIDALUS has none; the planner's g1 does): a track whose turn and hold --
until the last intruder's closest approach on it, + 2 s, as the bands' curve holds it --
come within the zone's hard clearance (or, from a start already closer, close in further)
conflicts too, and when every track conflicts the least bad is taken among the tracks that
keep clear of the zones. Otherwise the resolution could be a turn into a zone: a curve that
g1 rejects, so that the rescue and the separation-first step had nothing to fly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from companion.planning.initial_path import DEGREE, kept_start
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import Intruders, PlanningLimits
from mission.zones import ZoneSet

__all__ = ["BAND_STEP_DEG", "resolution", "band_curve", "dubins_points"]

BAND_STEP_DEG = 2.0
CURVE_RADIUS_FACTOR = 1.15
TIME_STEP_S = 0.25
TWO_PI = 2.0 * math.pi
START_M = 20.0  # the kept start of the bands' curve (position, tangent, curvature) is this short


@njit(cache=True)
def _fold_clearance(xn, xe, qt, radius, best, nan):
    """(best, nan) after the clearances |(xn, xe) - qt[i]| - radius[i] of one ownship point
    to the intruders qt (I, 2): the smallest so far, and whether one was NaN."""
    for i in range(qt.shape[0]):
        dn = xn - qt[i, 0]
        de = xe - qt[i, 1]
        m = math.sqrt(dn * dn + de * de) - radius[i]
        if m != m:
            nan = True
        elif m < best:
            best = m
    return best, nan


@njit(cache=True)
def _clearances(own, q, radius):
    """min over times and intruders of (|own[a, t] - q[t, i]| - radius[i]) per path a:
    ``own`` (A, T, 2) ownship paths, ``q`` (T, I, 2) intruder positions, ``radius`` (I,) ->
    (A,). The distance is sqrt(dn^2 + de^2) as numpy's norm over the last axis computes it;
    NaN if any term is NaN (numpy's min); +inf without intruders."""
    n_a, n_t = own.shape[0], own.shape[1]
    out = np.empty(n_a)
    for a in range(n_a):
        best, nan = math.inf, False
        for t in range(n_t):
            best, nan = _fold_clearance(own[a, t, 0], own[a, t, 1], q[t], radius, best, nan)
        out[a] = math.nan if nan else best
    return out


@njit(cache=True)
def _track_margins(p0n, p0e, psi0, delta, v, omega, t, q, radius):
    """``_clearances(_own_paths(...), q, radius)`` without the (A, T, 2) paths: each path's
    points computed where they are used, with ``_own_paths``' operations in its order."""
    n_a, n_t = delta.shape[0], t.shape[0]
    r = v / omega
    s0, c0 = math.sin(psi0), math.cos(psi0)
    out = np.empty(n_a)
    for a in range(n_a):
        d = delta[a]
        s = 1.0 if d > 0 else (-1.0 if d < 0 else 0.0)
        t_turn = abs(d) / omega
        best = math.inf
        nan = False
        for k in range(n_t):
            tt = min(t[k], t_turn)
            psi = psi0 + s * omega * tt
            sp, cp = math.sin(psi), math.cos(psi)
            if s != 0:
                xn = (r * s) * (sp - s0)
                xe = -(r * s) * (cp - c0)
            else:
                xn = v * tt * c0
                xe = v * tt * s0
            rest = max(t[k] - t_turn, 0.0) * v
            xn = p0n + xn + rest * cp
            xe = p0e + xe + rest * sp
            best, nan = _fold_clearance(xn, xe, q[k], radius, best, nan)
        out[a] = math.nan if nan else best
    return out


def _own_paths(p0, psi0, delta, v, omega, t):
    """Ownship positions (A, T, 2) turning by ``delta`` (A,) at ``omega`` then straight."""
    s = np.sign(delta)[:, None]
    t_turn = (np.abs(delta) / omega)[:, None]
    tt = np.minimum(t[None, :], t_turn)
    psi = psi0 + s * omega * tt
    r = v / omega
    with np.errstate(invalid="ignore"):
        xn = np.where(s != 0, (r * s) * (np.sin(psi) - np.sin(psi0)), v * tt * np.cos(psi0))
        xe = np.where(s != 0, -(r * s) * (np.cos(psi) - np.cos(psi0)), v * tt * np.sin(psi0))
    rest = np.maximum(t[None, :] - t_turn, 0.0) * v
    xn = p0[0] + xn + rest * np.cos(psi)
    xe = p0[1] + xe + rest * np.sin(psi)
    return np.stack([xn, xe], axis=-1)


def _hold_times(own: np.ndarray, q: np.ndarray, t: np.ndarray, t_turn: np.ndarray) -> np.ndarray:
    """How long each track of ``own`` (A, T, 2) is held: until the last intruder's (q: T, I,
    2) closest approach on it, or the end of the turn onto it (``t_turn``, (A,)), + 2 s."""
    if q.shape[1] == 0:
        return t_turn + 2.0
    dist = np.linalg.norm(own[:, :, None, :] - q[None, :, :, :], axis=-1)  # (A, T, I)
    return np.maximum(t[np.argmin(dist, axis=1)].max(axis=1), t_turn) + 2.0


def _zone_clear(
    p0: np.ndarray,
    psi0: float,
    delta: np.ndarray,
    v: float,
    omega: float,
    t: np.ndarray,
    q: np.ndarray,
    zones: ZoneSet,
    clear_m: float,
) -> np.ndarray | None:
    """Per track (A,): whether turning onto it and holding it for as long as the resolution
    would (:func:`_hold_times`) keeps ``clear_m`` from every zone -- or, from a start already
    closer than that, does not close in further. None when no zone is within reach of the
    look-ahead (every track clear)."""
    reach = v * float(t[-1]) + clear_m
    if len(zones) == 0 or not zones.near(p0[None, :], reach):
        return None
    own = _own_paths(p0, psi0, delta, v, omega, t)  # (A, T, 2)
    hold = _hold_times(own, q, t, np.abs(delta) / omega)
    d = zones.signed_distance(own, within_m=clear_m + 1.0)  # (A, T)
    d = np.where(t[None, :] <= hold[:, None], d, np.inf)
    need = min(clear_m, float(zones.signed_distance(p0[None, :])[0]))
    return d.min(axis=1) >= need


def resolution(
    p0: np.ndarray,
    psi0: float,
    intr: Intruders,
    lim: PlanningLimits,
    lookahead_s: float,
    zones: ZoneSet | None = None,
    zone_clear_m: float = 0.0,
) -> tuple[float, float, bool]:
    """(resolution track (rad), time to hold it before turning for the goal (s), whether it
    is conflict-free) for the ownship at ``p0`` on course ``psi0`` (module docstring). With
    ``zones``, a track whose turn and hold come within ``zone_clear_m`` of a zone is not
    conflict-free either; when no track is, the largest traffic margin is taken among the
    tracks that keep clear of the zones (among all of them if none does)."""
    deg = np.arange(-180.0, 180.0 + 1e-9, BAND_STEP_DEG)
    delta = np.radians(deg)
    v = lim.airspeed_m_s
    omega = v * lim.kappa_plan_per_m
    t = np.arange(0.0, lookahead_s + 1e-9, TIME_STEP_S)
    p0 = np.asarray(p0, float)
    q = intr.pos_m[None, :, :] + t[:, None, None] * intr.vel_m_s[None, :, :]  # (T, I, 2)
    radius = intr.radius_m.astype(float)
    margin = _track_margins(
        float(p0[0]), float(p0[1]), float(psi0), delta, float(v), float(omega), t, q, radius
    )  # (A,): the smallest predicted clearance on each track
    free = margin >= 0.0
    clear = None
    if zones is not None:
        clear = _zone_clear(p0, float(psi0), delta, float(v), float(omega), t, q, zones,
                            float(zone_clear_m))  # fmt: skip
    if clear is not None:
        free &= clear
    # nearest the current course; a right turn (delta > 0) first on ties
    order = np.lexsort((-np.sign(delta), np.abs(delta)))
    if free.any():
        a = int(order[np.argmax(free[order])])
    elif clear is not None and clear.any():
        a = int(np.argmax(np.where(clear, margin, -np.inf)))
    else:
        a = int(np.argmax(margin))
    # hold the track until every intruder's closest approach on it has passed
    own = _own_paths(p0, float(psi0), delta[a : a + 1], v, omega, t)  # (1, T, 2)
    hold = float(_hold_times(own, q, t, np.abs(delta[a : a + 1]) / omega)[0])
    return float(psi0 + delta[a]), min(hold, lookahead_s), bool(free[a])


def dubins_points(
    p0: np.ndarray, psi0: float, p1: np.ndarray, psi1: float, r: float, step_m: float
) -> np.ndarray | None:
    """Points ``step_m`` apart along the shortest turn-straight-turn path (Dubins CSC: RSR,
    LSL, RSL, LSR at radius ``r``) from pose (p0, psi0) to (p1, psi1); course psi from north
    towards east, so a right turn increases it. None if no CSC path exists."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    ok, out = _dubins_points(p0[0], p0[1], float(psi0), p1[0], p1[1], float(psi1), float(r),
                             float(step_m))  # fmt: skip
    return out if ok else None


@njit(cache=True)
def _dubins_points(p0n, p0e, psi0, p1n, p1e, psi1, r, step_m):
    """:func:`dubins_points` compiled: (found, points (n, 2))."""
    best = math.inf
    found = False
    bs0 = ba0 = bh = bl = bs1 = ba1 = 0.0
    for s0 in (1.0, -1.0):  # +1: right turn (clockwise seen from above)
        for s1 in (1.0, -1.0):
            c0n = p0n + s0 * r * -math.sin(psi0)
            c0e = p0e + s0 * r * math.cos(psi0)
            c1n = p1n + s1 * r * -math.sin(psi1)
            c1e = p1e + s1 * r * math.cos(psi1)
            dn, de = c1n - c0n, c1e - c0e
            dist = math.hypot(dn, de)
            if s0 == s1:
                if dist < 1e-9:
                    continue
                heading = math.atan2(de, dn)
                length = dist
            else:
                if dist < 2.0 * r:
                    continue
                length = math.sqrt(dist * dist - 4.0 * r * r)
                heading = math.atan2(de, dn) + s0 * math.atan2(2.0 * r, length)
            a0 = (s0 * (heading - psi0)) % TWO_PI
            a1 = (s1 * (psi1 - heading)) % TWO_PI
            total = r * (a0 + a1) + length
            if not found or total < best:
                found = True
                best, bs0, ba0, bh, bl, bs1, ba1 = total, s0, a0, heading, length, s1, a1
    if not found:
        return False, np.zeros((0, 2))
    total, s0, a0, heading, length, s1, a1 = best, bs0, ba0, bh, bl, bs1, ba1
    d = np.arange(0.0, total + 1e-9, step_m)
    c0n = p0n + s0 * r * -math.sin(psi0)
    c0e = p0e + s0 * r * math.cos(psi0)
    c1n = p1n + s1 * r * -math.sin(psi1)
    c1e = p1e + s1 * r * math.cos(psi1)
    q0n = c0n + s0 * r * math.sin(heading)
    q0e = c0e + s0 * r * -math.cos(heading)
    ch, sh = math.cos(heading), math.sin(heading)
    n = d.shape[0]
    out = np.empty((n + 1, 2))
    for j in range(n):  # the first turn, the straight, the last turn
        dj = d[j]
        if dj <= r * a0:
            psi_a = psi0 + s0 * dj / r
            out[j, 0] = c0n + s0 * r * math.sin(psi_a)
            out[j, 1] = c0e + s0 * r * -math.cos(psi_a)
        elif dj <= r * a0 + length:
            out[j, 0] = q0n + (dj - r * a0) * ch
            out[j, 1] = q0e + (dj - r * a0) * sh
        else:
            psi_b = psi1 - s1 * (total - dj) / r
            out[j, 0] = c1n + s1 * r * math.sin(psi_b)
            out[j, 1] = c1e + s1 * r * -math.cos(psi_b)
    out[n, 0], out[n, 1] = p1n, p1e
    return True, out


def _band_points(cp, track, hold_s, aim, yaw_goal, r, v, dt):
    """Ownship points ``dt`` apart in time from cp[2]: turn onto ``track`` and hold it until
    ``hold_s``, then the Dubins CSC path to ``aim`` on ``yaw_goal`` (None if there is none)."""
    cp = np.asarray(cp, dtype=float)
    aim = np.asarray(aim, dtype=float)
    ok, pts = _band_points_kernel(cp[1, 0], cp[1, 1], cp[2, 0], cp[2, 1], float(track),
                                  float(hold_s), aim[0], aim[1], float(yaw_goal), float(r),
                                  float(v), float(dt))  # fmt: skip
    return pts if ok else None


@njit(cache=True)
def _band_points_kernel(c1n, c1e, c2n, c2e, track, hold_s, aim_n, aim_e, yaw_goal, r, v, dt):
    """:func:`_band_points` compiled: (found, points (n, 2))."""
    omega = v / r
    psi0 = math.atan2(c2e - c1e, c2n - c1n)
    steps, t = 0, 0.0
    while t < hold_s:  # as many steps of dt as it takes to pass hold_s
        t += dt
        steps += 1
    err = (track - psi0 + math.pi) % TWO_PI - math.pi  # the turn onto the track, at omega
    sign = 1.0 if err > 0 else (-1.0 if err < 0 else 0.0)
    pts = np.empty((steps + 1, 2))
    pts[0, 0], pts[0, 1] = c2n, c2e
    sum_n = sum_e = 0.0
    psi = psi0
    for k in range(1, steps + 1):
        psi = psi0 + sign * min(k * omega * dt, abs(err))
        sum_n += v * dt * math.cos(psi)
        sum_e += v * dt * math.sin(psi)
        pts[k, 0], pts[k, 1] = c2n + sum_n, c2e + sum_e
    end_psi = psi if steps else psi0
    ok, way = _dubins_points(pts[steps, 0], pts[steps, 1], end_psi, aim_n, aim_e, yaw_goal, r,
                             v * dt)  # fmt: skip
    if not ok:
        return False, np.zeros((0, 2))
    out = np.empty((steps + way.shape[0], 2))
    out[: steps + 1] = pts
    out[steps + 1 :] = way[1:]
    return True, out


def _short_start(tail: NurbsCurve, start_m: float, max_inserts: int = 8) -> NurbsCurve:
    """``tail`` with knots inserted in its first span (halving it each time, the curve
    unchanged) until its third control point is within ``start_m`` of the first: the kept
    start of a curve from the cut is then that short, and the turn onto the resolution track
    begins there rather than one (possibly hundreds of metres long) span on."""
    curve = tail
    for _ in range(max_inserts):
        cp = np.asarray(curve.control_points, dtype=float)
        U = np.asarray(curve.knots, dtype=float)
        if curve.n_ctrl < 4 or np.linalg.norm(cp[2, :2] - cp[0, :2]) <= start_m or U[4] >= 1.0:
            break
        curve = curve.insert_knot(0.5 * float(U[4]))
    return curve


def band_curve(
    tail: NurbsCurve,
    track: float,
    hold_s: float,
    goal: np.ndarray,
    yaw_goal: float,
    lim: PlanningLimits,
    intr: Intruders | None = None,
    spacing_m: float = 40.0,
    hold_step_s: float = 2.0,
) -> NurbsCurve | None:
    """A curve from the cut (``tail``'s first three control points and knots u4, u5 kept, so
    position, tangent and curvature are continuous) that turns onto ``track`` at the
    planning curvature, holds it, then flies the Dubins path (turn, straight, turn at
    ``CURVE_RADIUS_FACTOR`` x the planning radius) to the goal's collinear end points.
    The hold is the shortest of 0, ``hold_step_s``, ... up to ``hold_s`` after which the whole
    way, flown at airspeed, keeps every intruder of ``intr`` (constant velocity) outside its
    radius; ``hold_s`` if none does (or without intruders). None if the tail is too short to
    keep its start or no Dubins path exists."""
    kept = kept_start(_short_start(tail, START_M))
    if kept is None:
        return None
    cp, w, u4, u5 = kept
    goal = np.asarray(goal, dtype=float)[:2]
    v = lim.airspeed_m_s
    d_goal = np.array([np.cos(yaw_goal), np.sin(yaw_goal)])
    r = CURVE_RADIUS_FACTOR / lim.kappa_plan_per_m  # the spline cuts inside its polygon
    dt = 0.25
    t0 = float(np.linalg.norm(cp[2] - cp[0])) / v  # cp[2] is about this far along from the cut
    lam = max(min(float(np.linalg.norm(goal - cp[2])) / 3.0, 3.0 * lim.min_turn_radius_m), 1.0)
    aim = goal - lam * d_goal
    pts = None
    holds = list(np.arange(0.0, hold_s, hold_step_s)) if intr is not None and len(intr) else []
    for h in holds + [hold_s]:
        pts = _band_points(cp, track, float(h), aim, yaw_goal, r, v, dt)
        if pts is None:
            continue
        if h == hold_s or intr is None or not len(intr):
            break
        t = t0 + dt * np.arange(pts.shape[0])
        q = intr.pos_m[None] + t[:, None, None] * intr.vel_m_s[None]  # (T, I, 2)
        if _clearances(pts[None], q, intr.radius_m.astype(float))[0] >= 0.0:
            break
    if pts is None:
        return None
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    marks = np.arange(spacing_m, arc[-1] - 0.5 * spacing_m, spacing_m)  # up to the aim point
    inner = np.column_stack([np.interp(marks, arc, pts[:, 0]), np.interp(marks, arc, pts[:, 1])])
    end = [goal - (2.0 / 3.0) * lam * d_goal, goal]
    P = np.vstack([cp[:3], inner, [pts[-1]], end])
    n = P.shape[0]
    if n < 7:
        return None
    weights = np.concatenate([w[:3], np.ones(n - 3)])
    rest = np.linspace(u5, 1.0, n - 4)[1:-1]
    knots = np.concatenate([np.zeros(4), [u4, u5], rest, np.ones(4)])
    try:
        return NurbsCurve(P, weights, DEGREE, knots)
    except ValueError:
        return None
