"""Intruders for one replan, and the traffic-only check of a curve already accepted.

Inputs: :class:`companion.state.Track` s valid at ``now`` (the tracker predicts them to the
query time and drops those outside R_view and the vertical band), the aircraft's (north_m,
east_m) position, the cut time and the :class:`PlanningLimits`. Output: the optimisation
problem's :class:`Intruders` (north/east positions at the cut time, velocities, protected
radii). Pure; flags are added to the caller's set.

What the planner still does itself: VO on, each track is predicted to the cut time t + t_s,
where the aircraft will be at s = 0 of the curve being planned (VO off: obstacles stay at their
position now); non-finite tracks are dropped ("bad_track"); tracks beyond R_view are ignored
(the tracker's are all inside it already; the kinematic loop hands over every intruder present,
so this is where its view range applies); an intruder already closer than the VO radius gets
0.9 x its distance as radius ("intruder_inside_safe_radius"), so only "do not close in" is
asked of a conflict that can no longer be avoided.

The separation-first step's checks of a candidate curve as flown at airspeed over a
look-ahead are here too: :func:`predicted_separation` (against the intruders at constant
velocity) and :func:`zones_kept_ahead` (the zones' hard clearance over the same window).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from companion.planning.kernels import np_clip_array, np_clip_scalar, np_maximum
from companion.planning.problem import Intruders, PlanningLimits
from companion.planning.progress import CurveTable
from companion.state import Track
from mission.zones import ZoneSet

__all__ = ["intruders_at_cut", "traffic_ok"]


def intruders_at_cut(
    tracks: Sequence[Track],
    pos: np.ndarray,
    now: float,
    t_cut: float,
    lim: PlanningLimits,
    flags: set[str],
) -> Intruders:
    """The intruders the replan at ``now`` plans against (module docstring)."""
    pos_n, pos_e = float(pos[0]), float(pos[1])
    vo = lim.vo_radius_m
    t_at = t_cut if lim.use_vo else now
    P, V, R = [], [], []
    inside = False
    for tr in tracks:
        p0, v = tr.position_ned_m[:2], tr.velocity_ned_m_s[:2]
        if not (_finite(p0) and _finite(v) and math.isfinite(tr.t_s)):
            flags.add("bad_track")
            continue
        dist = _hypot(float(p0[0]) - pos_n, float(p0[1]) - pos_e)
        if dist > lim.view_range_m:
            continue
        P.append(tr.predict(t_at).position_ned_m[:2])
        V.append(v)
        inside |= dist < vo
        R.append(0.9 * dist if dist < vo else vo)
    if not P:
        return Intruders.empty()
    if inside:
        flags.add("intruder_inside_safe_radius")
    return Intruders(np.array(P), np.array(V, dtype=float), np.array(R))


@njit(cache=True)
def _hypot(x: float, y: float) -> float:
    """``np.hypot`` of two floats: the C library's hypot, which both call (Python's
    math.hypot is its own algorithm and differs in the last bit now and then)."""
    return math.hypot(x, y)


def _finite(a) -> bool:
    """``np.all(np.isfinite(a))`` of a track's (2,) slice."""
    if len(a) == 2:
        return math.isfinite(a[0]) and math.isfinite(a[1])
    return bool(np.all(np.isfinite(a)))


@njit(cache=True)
def _sample_index(arc, marks):
    """``np.unique(np.minimum(np.searchsorted(arc, marks), arc.size - 1))``: the first sample
    at or beyond each mark, each once, in increasing order."""
    m = arc.shape[0]
    found = np.empty(marks.shape[0], dtype=np.int64)
    ordered = True
    for q in range(marks.shape[0]):
        key = marks[q]
        lo, hi = 0, m
        while lo < hi:  # numpy's order: NaN after everything
            mid = (lo + hi) // 2
            a = arc[mid]
            if a < key or (key != key and a == a):
                lo = mid + 1
            else:
                hi = mid
        found[q] = min(lo, m - 1)
        if q and found[q] < found[q - 1]:
            ordered = False
    if not ordered:
        return np.unique(found)
    out = np.empty(marks.shape[0], dtype=np.int64)
    cnt = 0
    for q in range(marks.shape[0]):
        if cnt == 0 or found[q] != out[cnt - 1]:
            out[cnt] = found[q]
            cnt += 1
    return out[:cnt]


@njit(cache=True)
def _table_traffic(pts, tan, arc, idx, ipos, ivel, radius, params):
    """:func:`~companion.planning.problem.traffic_violation` of one table's samples ``idx``
    (1, len(idx), I): the same operations per sample and intruder, in the same order.
    ``params`` = (airspeed, horizon, use_vo, remaining_horizon, min_h, max_h, whole_path)."""
    airspeed, horizon = params[0], params[1]
    use_vo, remaining = params[2] != 0.0, params[3] != 0.0
    h_min, h_max, whole = params[4], params[5], params[6] != 0.0
    reach = airspeed * horizon
    n_i = ipos.shape[0]
    out = np.empty((1, idx.shape[0], n_i))
    for jj in range(idx.shape[0]):
        j = idx[jj]
        pn = pts[j, 0]
        pe = pts[j, 1]
        if not use_vo:
            for q in range(n_i):
                dn = ipos[q, 0] - pn
                de = ipos[q, 1] - pe
                out[0, jj, q] = radius[q] - math.sqrt(dn * dn + de * de)
            continue
        t = arc[j] / airspeed
        dn1 = tan[j, 0]
        de1 = tan[j, 1]
        scale = airspeed / np_maximum(math.sqrt(dn1 * dn1 + de1 * de1), 1e-12)
        h = np_clip_scalar(horizon - t, h_min, h_max)
        far = not (whole and remaining) and not (arc[j] <= reach)
        for q in range(n_i):
            ivn = ivel[q, 0]
            ive = ivel[q, 1]
            px = ipos[q, 0] + t * ivn - pn
            py = ipos[q, 1] + t * ive - pe
            vx = dn1 * scale - ivn
            vy = de1 * scale - ive
            vv = np_maximum(vx * vx + vy * vy, 1e-12)
            ts = (px * vx + py * vy) / vv
            if remaining:  # np.clip(ts, 0.0, h): h an array
                ts = np_clip_array(ts, 0.0, h)
            else:  # np.clip(ts, 0.0, horizon)
                ts = np_clip_scalar(ts, 0.0, horizon)
            px -= ts * vx
            py -= ts * vy
            v = radius[q] - math.sqrt(px * px + py * py)
            out[0, jj, q] = -np.inf if far else v
    return out


_MARKS: dict = {}


def _horizon_marks(lim: PlanningLimits) -> np.ndarray:
    """``np.arange(0, 1.2 x the horizon's reach, vo_spacing_m)``, fixed per limits."""
    key = (lim.airspeed_m_s, lim.horizon_s, lim.vo_spacing_m)
    marks = _MARKS.get(key)
    if marks is None:
        marks = np.arange(0.0, 1.2 * lim.airspeed_m_s * lim.horizon_s, lim.vo_spacing_m)
        marks.setflags(write=False)
        if len(_MARKS) < 64:
            _MARKS[key] = marks
    return marks


_LAST_PARAMS: tuple = (None, None)  # the last limits seen and their kernel parameters


def _params(lim: PlanningLimits) -> np.ndarray:
    """The kernel's parameters of ``lim`` (frozen: built once for the limits in use)."""
    global _LAST_PARAMS
    last = _LAST_PARAMS
    if last[0] is lim:
        return last[1]
    params = np.array(
        [
            lim.airspeed_m_s,
            lim.horizon_s,
            float(lim.use_vo),
            float(lim.vo_remaining_horizon),
            lim.vo_min_horizon_s,
            lim.vo_max_horizon_s,
            float(lim.vo_whole_path),
        ]
    )
    params.setflags(write=False)
    _LAST_PARAMS = (lim, params)
    return params


def _f64(a: object) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def traffic_ok(table: CurveTable, intr: Intruders, lim: PlanningLimits) -> tuple[bool, float]:
    """(no traffic violation, summed violation) of the curve sampled in ``table``: a curve
    whose zones and curvature were checked when it was accepted, re-checked against moving
    traffic without building a problem. VO on, samples every ``vo_spacing_m`` (up to 1.2 x
    the horizon's reach unless ``vo_whole_path``) are checked. The violations are
    :func:`~companion.planning.problem.traffic_violation` 's, computed in one compiled pass
    (:func:`_table_traffic`, the same bits); their positive parts are summed by numpy."""
    if len(intr) == 0:
        return True, 0.0
    arc = _f64(table.arc_m)
    if lim.use_vo and lim.vo_whole_path and lim.vo_remaining_horizon:
        marks = np.arange(0.0, arc[-1] + lim.vo_spacing_m, lim.vo_spacing_m)
        idx = _sample_index(arc, _f64(marks))
    elif lim.use_vo:
        idx = _sample_index(arc, _horizon_marks(lim))
    else:
        idx = np.arange(arc.size)
    v = _table_traffic(
        _f64(table.points_m),
        _f64(table.tangents),
        arc,
        idx,
        _f64(intr.pos_m).reshape(-1, 2),
        _f64(intr.vel_m_s).reshape(-1, 2),
        _f64(intr.radius_m).reshape(-1),
        _params(lim),
    )
    viol = float(np.maximum(v, 0.0).sum())
    return viol == 0.0, viol


def predicted_separation(
    table: CurveTable, intr: Intruders, airspeed_m_s: float, lookahead_s: float, dt_s: float = 0.25
) -> float:
    """The smallest horizontal distance (m) between the ownship flying the curve sampled in
    ``table`` at airspeed from its start (straight on along its end tangent past its end)
    and the intruders at constant velocity, over ``lookahead_s``: the separation the curve
    would actually keep, where the VO constraint's margin and straight-line extrapolation
    only bound it. +inf without intruders."""
    if len(intr) == 0:
        return math.inf
    t = np.arange(0.0, lookahead_s + 1e-9, dt_s)
    along = t * airspeed_m_s
    arc, pts = table.arc_m, table.points_m
    own = np.column_stack([np.interp(along, arc, pts[:, 0]), np.interp(along, arc, pts[:, 1])])
    past = along > arc[-1]
    if past.any():
        end = pts[-1] - pts[-2] if pts.shape[0] > 1 else np.zeros(2)
        end = end / max(float(np.hypot(end[0], end[1])), 1e-9)
        own[past] = pts[-1] + (along[past] - arc[-1])[:, None] * end[None, :]
    q = intr.pos_m[None, :, :] + t[:, None, None] * intr.vel_m_s[None, :, :]
    return float(np.min(np.hypot(own[:, None, 0] - q[..., 0], own[:, None, 1] - q[..., 1])))


def zones_kept_ahead(
    table: CurveTable,
    zones: ZoneSet,
    clear_m: float,
    airspeed_m_s: float,
    lookahead_s: float,
) -> bool:
    """Whether the curve in ``table``, flown at airspeed from its start, keeps ``clear_m``
    from every zone over its first ``lookahead_s`` (or, from a start already closer, does
    not close in further there): the window :func:`predicted_separation` judges its
    separation over. What the curve does beyond it is left to the replans that follow."""
    if len(zones) == 0:
        return True
    arc, pts = table.arc_m, table.points_m
    ahead = pts[arc <= airspeed_m_s * lookahead_s]
    d = zones.signed_distance(ahead, within_m=clear_m + 1.0)
    need = min(clear_m, float(d[0]))
    return bool(d.min() >= need)
