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
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from companion.planning.initial_path import DEGREE, kept_start
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import Intruders, PlanningLimits

__all__ = ["BAND_STEP_DEG", "resolution", "band_curve", "dubins_points"]

BAND_STEP_DEG = 2.0
CURVE_RADIUS_FACTOR = 1.15
TIME_STEP_S = 0.25
START_M = 20.0  # the kept start of the bands' curve (position, tangent, curvature) is this short


@njit(cache=True)
def _clearances(own, q, radius):
    """min over times and intruders of (|own[a, t] - q[t, i]| - radius[i]) per path a:
    ``own`` (A, T, 2) ownship paths, ``q`` (T, I, 2) intruder positions, ``radius`` (I,) ->
    (A,). The distance is sqrt(dn^2 + de^2) as numpy's norm over the last axis computes it;
    NaN if any term is NaN (numpy's min); +inf without intruders."""
    n_a, n_t, n_i = own.shape[0], own.shape[1], q.shape[1]
    out = np.empty(n_a)
    for a in range(n_a):
        best = math.inf
        nan = False
        for t in range(n_t):
            for i in range(n_i):
                dn = own[a, t, 0] - q[t, i, 0]
                de = own[a, t, 1] - q[t, i, 1]
                v = math.sqrt(dn * dn + de * de) - radius[i]
                if v != v:
                    nan = True
                elif v < best:
                    best = v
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


def resolution(
    p0: np.ndarray, psi0: float, intr: Intruders, lim: PlanningLimits, lookahead_s: float
) -> tuple[float, float, bool]:
    """(resolution track (rad), time to hold it before turning for the goal (s), whether it
    is conflict-free) for the ownship at ``p0`` on course ``psi0`` (module docstring)."""
    deg = np.arange(-180.0, 180.0 + 1e-9, BAND_STEP_DEG)
    delta = np.radians(deg)
    v = lim.airspeed_m_s
    omega = v * lim.kappa_plan_per_m
    t = np.arange(0.0, lookahead_s + 1e-9, TIME_STEP_S)
    own = _own_paths(np.asarray(p0, float), float(psi0), delta, v, omega, t)  # (A, T, 2)
    q = intr.pos_m[None, :, :] + t[:, None, None] * intr.vel_m_s[None, :, :]  # (T, I, 2)
    margin = _clearances(own, np.ascontiguousarray(q), intr.radius_m.astype(float))  # (A,)
    free = margin >= 0.0
    # nearest the current course; a right turn (delta > 0) first on ties
    order = np.lexsort((-np.sign(delta), np.abs(delta)))
    if free.any():
        a = int(order[np.argmax(free[order])])
    else:
        a = int(np.argmax(margin))
    # hold the track until every intruder's closest approach on it has passed
    k_cpa = np.argmin(np.linalg.norm(own[a][:, None, :] - q, axis=-1), axis=0)  # (I,)
    t_turn = abs(delta[a]) / omega
    hold = float(max(t[k_cpa].max() if k_cpa.size else 0.0, t_turn) + 2.0)
    return float(psi0 + delta[a]), min(hold, lookahead_s), bool(free[a])


def dubins_points(
    p0: np.ndarray, psi0: float, p1: np.ndarray, psi1: float, r: float, step_m: float
) -> np.ndarray | None:
    """Points ``step_m`` apart along the shortest turn-straight-turn path (Dubins CSC: RSR,
    LSL, RSL, LSR at radius ``r``) from pose (p0, psi0) to (p1, psi1); course psi from north
    towards east, so a right turn increases it. None if no CSC path exists."""
    best = None
    for s0 in (1.0, -1.0):  # +1: right turn (clockwise seen from above)
        for s1 in (1.0, -1.0):
            c0 = p0 + s0 * r * np.array([-np.sin(psi0), np.cos(psi0)])
            c1 = p1 + s1 * r * np.array([-np.sin(psi1), np.cos(psi1)])
            dc = c1 - c0
            dist = float(np.hypot(*dc))
            if s0 == s1:
                if dist < 1e-9:
                    continue
                heading = float(np.arctan2(dc[1], dc[0]))
                length = dist
            else:
                if dist < 2.0 * r:
                    continue
                length = float(np.sqrt(dist * dist - 4.0 * r * r))
                heading = float(np.arctan2(dc[1], dc[0])) + s0 * np.arctan2(2.0 * r, length)
            a0 = (s0 * (heading - psi0)) % (2.0 * np.pi)
            a1 = (s1 * (psi1 - heading)) % (2.0 * np.pi)
            total = r * (a0 + a1) + length
            if best is None or total < best[0]:
                best = (total, s0, a0, heading, length, s1, a1)
    if best is None:
        return None
    total, s0, a0, heading, length, s1, a1 = best
    d = np.arange(0.0, total + 1e-9, step_m)
    c0 = p0 + s0 * r * np.array([-np.sin(psi0), np.cos(psi0)])
    c1 = p1 + s1 * r * np.array([-np.sin(psi1), np.cos(psi1)])
    q0 = c0 + s0 * r * np.array([np.sin(heading), -np.cos(heading)])
    # the first turn, the straight, the last turn: each sample on the part its distance is in
    psi_a = psi0 + s0 * d / r
    turn0 = c0 + s0 * r * np.column_stack([np.sin(psi_a), -np.cos(psi_a)])
    straight = q0 + (d - r * a0)[:, None] * np.array([np.cos(heading), np.sin(heading)])
    psi_b = psi1 - s1 * (total - d) / r
    turn1 = c1 + s1 * r * np.column_stack([np.sin(psi_b), -np.cos(psi_b)])
    part = np.where(d <= r * a0, 0, np.where(d <= r * a0 + length, 1, 2))[:, None]
    out = np.where(part == 0, turn0, np.where(part == 1, straight, turn1))
    return np.vstack([out, np.asarray(p1, dtype=float)[None, :]])


def _band_points(cp, track, hold_s, aim, yaw_goal, r, v, dt):
    """Ownship points ``dt`` apart in time from cp[2]: turn onto ``track`` and hold it until
    ``hold_s``, then the Dubins CSC path to ``aim`` on ``yaw_goal`` (None if there is none)."""
    omega = v / r
    tan0 = cp[2] - cp[1]
    psi0 = float(np.arctan2(tan0[1], tan0[0]))
    steps, t = 0, 0.0
    while t < hold_s:  # as many steps of dt as it takes to pass hold_s
        t += dt
        steps += 1
    err = (track - psi0 + np.pi) % (2.0 * np.pi) - np.pi  # the turn onto the track, at omega
    k = np.arange(1, steps + 1)
    psi = psi0 + np.sign(err) * np.minimum(k * omega * dt, abs(err))
    step = v * dt * np.column_stack([np.cos(psi), np.sin(psi)])
    pts = np.vstack([cp[2][None, :], cp[2] + np.cumsum(step, axis=0)])
    end_psi = float(psi[-1]) if steps else psi0
    way = dubins_points(pts[-1], end_psi, aim, float(yaw_goal), r, v * dt)
    if way is None:
        return None
    return np.vstack([pts, way[1:]])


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
