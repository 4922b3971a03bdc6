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
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from companion.planning.problem import Intruders, PlanningLimits, traffic_violation
from companion.planning.progress import CurveTable
from companion.state import Track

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
    rows = []
    for tr in tracks:
        p0, v = tr.position_ned_m[:2], tr.velocity_ned_m_s[:2]
        if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(v)) and np.isfinite(tr.t_s)):
            flags.add("bad_track")
            continue
        dist = float(np.hypot(*(p0 - pos)))
        if dist > lim.view_range_m:
            continue
        rows.append((tr.predict(t_cut if lim.use_vo else now).position_ned_m[:2], v, dist))
    if not rows:
        return Intruders.empty()
    P = np.array([r[0] for r in rows])
    V = np.array([r[1] for r in rows], dtype=float)
    dist = np.array([r[2] for r in rows])
    R = np.full(len(rows), lim.vo_radius_m)
    inside = dist < lim.vo_radius_m
    if inside.any():
        flags.add("intruder_inside_safe_radius")
        R = np.where(inside, 0.9 * dist, R)
    return Intruders(P, V, R)


def traffic_ok(table: CurveTable, intr: Intruders, lim: PlanningLimits) -> tuple[bool, float]:
    """(no traffic violation, summed violation) of the curve sampled in ``table``: a curve
    whose zones and curvature were checked when it was accepted, re-checked against moving
    traffic without building a problem. VO on, samples every ``vo_spacing_m`` (up to 1.2 x
    the horizon's reach unless ``vo_whole_path``) are checked."""
    if len(intr) == 0:
        return True, 0.0
    arc = table.arc_m
    if lim.use_vo and lim.vo_whole_path and lim.vo_remaining_horizon:
        marks = np.arange(0.0, arc[-1] + lim.vo_spacing_m, lim.vo_spacing_m)
        idx = np.unique(np.minimum(np.searchsorted(arc, marks), arc.size - 1))
    elif lim.use_vo:
        marks = np.arange(0.0, 1.2 * lim.airspeed_m_s * lim.horizon_s, lim.vo_spacing_m)
        idx = np.unique(np.minimum(np.searchsorted(arc, marks), arc.size - 1))
    else:
        idx = np.arange(arc.size)
    v = traffic_violation(
        table.points_m[None, idx], table.tangents[None, idx], arc[None, idx], intr, lim
    )
    viol = float(np.maximum(v, 0.0).sum())
    return viol == 0.0, viol
