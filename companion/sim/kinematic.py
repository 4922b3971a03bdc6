"""Deterministic kinematic closed loop: Dubins aircraft + vector-field guidance + online planner.

Inputs: waypoints, no-fly zones, intruders (in-code :class:`~companion.sim.traffic.Intruder` s or
scenario ``TrafficSpec`` s), a :class:`~companion.planning.planner.PlannerConfig`, the duration
and the step sizes. Output: a :class:`ClosedLoopResult` (the flown trajectory, intruder
trajectories, per-replan statistics and the outcome metrics). Rates: aircraft and guidance at
1 / dt_s (default 50 Hz), planner every t_s (0.1 s) of simulated time, traffic sensed perfectly
at every replan (position and velocity valid at that instant). State: all inside one call; the
planner's clock is injected (default: a clock that does not advance, so runs repeat bit for bit
and no deadline truncates the optimiser; pass ``time.perf_counter`` to measure replan times).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from companion.guidance.vector_field import GuidanceParams, PathTable, guidance_command
from companion.planning.initial_path import Waypoint
from companion.planning.planner import Planner, PlannerConfig
from companion.sim.dubins import DubinsParams, DubinsState, dubins_step
from companion.sim.traffic import TrafficModel
from companion.state import Track, VehicleState
from mission.zones import ZoneSet

__all__ = ["ClosedLoopResult", "run_closed_loop", "run_scenario", "frozen_clock"]


def frozen_clock() -> float:
    """A clock that never advances (deterministic runs, no deadline cut-off)."""
    return 0.0


@dataclass(frozen=True)
class ClosedLoopResult:
    t_s: np.ndarray  # (T,)
    own_m: np.ndarray  # (T, 2) north, east
    course_rad: np.ndarray  # (T,)
    intruders_m: dict  # icao -> (T, 2), NaN where absent
    replan_ms: np.ndarray  # (R,) elapsed per replan, as read from the planner's clock
    replans: int
    optimised: int
    infeasible_replans: int
    flags: dict  # flag -> count over all replans
    min_separation_m: float | None
    losses_of_separation: int  # intruders that came closer than R_safe at least once
    min_zone_distance_m: float | None  # signed distance (m), < 0 = incursion
    nfz_incursions: int
    waypoint_reached: tuple[bool, ...]  # per waypoint after the first, in order
    waypoint_yaw_error_deg: tuple[float, ...]  # at the point of closest approach
    waypoint_miss_m: tuple[float, ...]
    max_flown_curvature_per_m: float
    max_cross_track_m: float
    mission_complete: bool
    flown_length_m: float


def _metrics(waypoints, zones, safe_radius_m, t, own, course, intr, v_m_s, dt):
    min_sep = None
    losses = 0
    for traj in intr.values():
        d = np.hypot(*(traj - own).T)
        d = d[np.isfinite(d)]
        if d.size:
            min_sep = float(d.min()) if min_sep is None else min(min_sep, float(d.min()))
            losses += int(d.min() < safe_radius_m)
    zd = None
    incursions = 0
    if len(zones):
        sd = zones.signed_distance(own)
        zd = float(sd.min())
        incursions = int(np.count_nonzero(np.diff((sd < 0).astype(int)) == 1) + (sd[0] < 0))
    reached, yaw_err, miss = [], [], []
    start = 0
    for wp in waypoints[1:]:
        d = np.hypot(*(own[start:] - wp.position_m).T)
        if d.size == 0:
            reached.append(False)
            yaw_err.append(float("nan"))
            miss.append(float("nan"))
            continue
        # first local minimum within the acceptance radius, else the global minimum
        inside = np.flatnonzero(d <= wp.acceptance_radius_m)
        if inside.size:
            seg_end = inside[0]
            while seg_end + 1 < d.size and d[seg_end + 1] <= wp.acceptance_radius_m:
                seg_end += 1
            k = inside[0] + int(np.argmin(d[inside[0] : seg_end + 1]))
        else:
            k = int(np.argmin(d))
        reached.append(bool(d[k] <= wp.acceptance_radius_m))
        miss.append(float(d[k]))
        if wp.yaw_rad is None:
            yaw_err.append(0.0)
        else:
            e = (course[start + k] - wp.yaw_rad + np.pi) % (2 * np.pi) - np.pi
            yaw_err.append(float(np.degrees(abs(e))))
        start += k
    dpsi = np.abs((np.diff(course) + np.pi) % (2 * np.pi) - np.pi)
    kappa = float(dpsi.max() / (v_m_s * dt)) if dpsi.size else 0.0
    return min_sep, losses, zd, incursions, tuple(reached), tuple(yaw_err), tuple(miss), kappa


def run_closed_loop(
    waypoints: Sequence[Waypoint],
    intruders: Sequence[object] | TrafficModel = (),
    zones: Sequence[object] | ZoneSet = (),
    config: PlannerConfig | None = None,
    *,
    duration_s: float = 200.0,
    dt_s: float = 0.02,
    seed: int = 0,
    clock: Callable[[], float] = frozen_clock,
    guidance: GuidanceParams | None = None,
    use_vo: bool | None = None,
    planner: Planner | None = None,
    trace: list | None = None,
) -> ClosedLoopResult:
    """Fly the mission from waypoint 0 (on its yaw) until complete or ``duration_s``.

    ``trace``: if a list is given, every PlanResult is appended to it (diagnostics)."""
    config = config or PlannerConfig()
    if use_vo is not None:
        config = replace(config, limits=replace(config.limits, use_vo=use_vo))
    lim = config.limits
    zs = zones if isinstance(zones, ZoneSet) else ZoneSet.from_specs(zones)
    traffic = intruders if isinstance(intruders, TrafficModel) else TrafficModel.of(intruders)
    if planner is None:
        planner = Planner(waypoints, zs, config, seed=seed, clock=clock)
    gp = guidance or GuidanceParams(
        airspeed_m_s=lim.airspeed_m_s, kappa_max_per_m=lim.kappa_max_per_m
    )
    dp = DubinsParams(lim.airspeed_m_s, lim.kappa_max_per_m)
    yaw0 = planner.legs[0].yaw_start_rad
    state = DubinsState(waypoints[0].north_m, waypoints[0].east_m, yaw0, 0.0)
    every = max(1, int(round(config.replan_period_s / dt_s)))
    n_steps = int(round(duration_s / dt_s))
    t_hist, own_hist, course_hist = [], [], []
    intr_hist: dict[int, list] = {}
    replan_ms, flags = [], {}
    infeasible = optimised = 0
    table = None
    hint = None
    xtrack = 0.0
    complete = False
    stop_at = n_steps
    for k in range(n_steps + 1):
        if k > stop_at:
            break
        now = k * dt_s
        present = traffic.states_at(now)
        t_hist.append(now)
        own_hist.append(state.position_m)
        course_hist.append(state.course_rad)
        for icao, p, _ in present:
            intr_hist.setdefault(icao, [None] * (len(t_hist) - 1)).append(p)
        for hist in intr_hist.values():
            if len(hist) < len(t_hist):
                hist.append(None)
        if k % every == 0 and not complete:
            v = lim.airspeed_m_s * np.array([np.cos(state.course_rad), np.sin(state.course_rad)])
            own = VehicleState(now, state.north_m, state.east_m, 0.0, float(v[0]), float(v[1]))
            tracks = [Track.level(i, now, p[0], p[1], vv[0], vv[1]) for i, p, vv in present]
            res = planner.step(own, tracks, now)
            replan_ms.append(1e3 * res.elapsed_s)
            if trace is not None:
                trace.append(res)
            for f in res.flags:
                flags[f] = flags.get(f, 0) + 1
            infeasible += "infeasible_kept_previous" in res.flags
            optimised += res.optimised
            if res.mission_complete and not complete:
                # fly on past the last waypoint so its closest approach is in the trajectory
                complete = True
                extra = 2.0 * waypoints[-1].acceptance_radius_m / lim.airspeed_m_s + 1.0
                stop_at = min(n_steps, k + int(extra / dt_s))
            if table is None or res.changed:
                table = PathTable.from_curves(res.path)
                hint = None
        cmd = guidance_command(table, state.position_m, state.course_rad, gp, hint)
        hint = cmd.index
        if not complete:
            xtrack = max(xtrack, cmd.distance_m)
        state = dubins_step(state, cmd.turn_rate_rad_s, dt_s, dp)
    t = np.array(t_hist)
    own = np.array(own_hist)
    course = np.array(course_hist)
    intr = {
        i: np.array([p if p is not None else (np.nan, np.nan) for p in h], dtype=float)
        for i, h in intr_hist.items()
    }
    m = _metrics(waypoints, zs, lim.safe_radius_m, t, own, course, intr, lim.airspeed_m_s, dt_s)
    return ClosedLoopResult(
        t_s=t,
        own_m=own,
        course_rad=course,
        intruders_m=intr,
        replan_ms=np.array(replan_ms),
        replans=len(replan_ms),
        optimised=optimised,
        infeasible_replans=infeasible,
        flags=flags,
        min_separation_m=m[0],
        losses_of_separation=m[1],
        min_zone_distance_m=m[2],
        nfz_incursions=m[3],
        waypoint_reached=m[4],
        waypoint_yaw_error_deg=m[5],
        waypoint_miss_m=m[6],
        max_flown_curvature_per_m=m[7],
        max_cross_track_m=xtrack,
        mission_complete=complete,
        flown_length_m=float(np.sum(np.hypot(*np.diff(own, axis=0).T))),
    )


@dataclass(frozen=True)
class _InBand:
    """A scenario intruder seen only while within the vertical band about our altitude."""

    spec: object
    own_down_m: float
    band_m: float

    @property
    def icao(self) -> int:
        return int(self.spec.icao)

    def state_at(self, t_s: float):
        st = self.spec.state_at(t_s)
        if st is None or abs(float(st[0][2]) - self.own_down_m) > self.band_m:
            return None
        return st


def run_scenario(scenario: object, *, use_vo: bool = True, seed: int = 0, **kw) -> ClosedLoopResult:
    """Closed loop from a ``mission.scenario.Scenario`` (duck-typed: aircraft, mission,
    no_fly_zones, traffic, sensing.range_m, duration_s, altitude_m, separation_band_m).

    The loop is planar at the scenario altitude: an intruder exists for the planner and for
    the separation figures only while its altitude is within ``separation_band_m`` of ours."""
    from companion.planning.problem import PlanningLimits

    ac = scenario.aircraft
    limits = PlanningLimits(
        airspeed_m_s=float(ac.airspeed_m_s),
        min_turn_radius_m=float(ac.min_turn_radius_m),
        safe_radius_m=float(ac.safe_radius_m),
        view_range_m=float(getattr(getattr(scenario, "sensing", None), "range_m", 1500.0)),
        use_vo=use_vo,
    )
    wps = [
        Waypoint(
            w.north_m,
            w.east_m,
            None if w.yaw_deg is None else float(np.radians(w.yaw_deg)),
            float(getattr(w, "acceptance_radius_m", 50.0)),
        )
        for w in scenario.mission
    ]
    kw.setdefault("duration_s", float(scenario.duration_s))
    config = kw.pop("config", None) or PlannerConfig(limits=limits)
    own_down = -float(getattr(scenario, "altitude_m", 0.0))
    band = float(getattr(scenario, "separation_band_m", 30.0))
    traffic = TrafficModel.of(_InBand(t, own_down, band) for t in scenario.traffic)
    return run_closed_loop(wps, traffic, scenario.no_fly_zones, config, seed=seed, **kw)


def wall_clock() -> float:
    return time.perf_counter()
