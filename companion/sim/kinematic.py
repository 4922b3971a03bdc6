"""Deterministic kinematic closed loop: Dubins aircraft + vector-field guidance + online planner.

Inputs: waypoints, no-fly zones, intruders (in-code :class:`~companion.sim.traffic.Intruder` s or
scenario ``TrafficSpec`` s), a :class:`~companion.planning.planner.PlannerConfig`, the duration
and the step sizes. Output: a :class:`ClosedLoopResult` (the flown trajectory, intruder
trajectories, per-replan statistics and the outcome). Rates: aircraft and guidance at
1 / dt_s (default 50 Hz), planner every t_s (0.1 s) of simulated time, traffic sensed perfectly
at every replan (position and velocity valid at that instant). State: all inside one call; the
planner's clock is injected (default: a clock that does not advance, so runs repeat bit for bit
and no deadline truncates the optimiser; pass ``time.perf_counter`` to measure replan times).

The loop is level at ``altitude_m``: ownship down is ``-altitude_m`` and an intruder is sensed
(for the planner, and in ``intruders_m``) only while its down is within ``separation_band_m``
of ours. The outcome is scored by ``mission.scoring`` from the truth log of every step
(:mod:`companion.sim.outcome`), with the header a SITL flight of the same mission writes, so
losses of separation (episodes), incursions and waypoints reached mean what they mean for a
SITL flight.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from companion.guidance.vector_field import GuidanceParams, PathTable, guidance_command
from companion.planning.initial_path import Waypoint
from companion.planning.planner import Planner, PlannerConfig
from companion.sim.dubins import DubinsParams, DubinsState, dubins_step
from companion.sim.outcome import (
    IntruderTruth,
    Trajectory,
    truth_header,
    truth_log,
    waypoint_passes,
)
from companion.sim.traffic import TrafficModel
from companion.state import Track, VehicleState
from mission.scoring import score
from mission.truth import TruthLog, header_from_scenario
from mission.zones import ZoneSet

__all__ = ["ClosedLoopResult", "run_closed_loop", "run_scenario", "frozen_clock"]


def frozen_clock() -> float:
    """A clock that never advances (deterministic runs, no deadline cut-off)."""
    return 0.0


@dataclass(frozen=True)
class ClosedLoopResult:
    """A closed-loop run. The outcome figures are ``summary``'s (``mission.scoring.score`` of
    ``truth``, with the replan statistics); the properties below read them under the names
    callers use. ``waypoint_yaw_error_deg`` / ``waypoint_miss_m``: per waypoint after the
    first, at the closest sample of its pass (:func:`companion.sim.outcome.waypoint_passes`)."""

    t_s: np.ndarray  # (T,)
    own_m: np.ndarray  # (T, 2) north, east
    course_rad: np.ndarray  # (T,)
    intruders_m: dict  # icao -> (T, 2) as sensed (in the vertical band), NaN where absent
    replan_ms: np.ndarray  # (R,) elapsed per replan, as read from the planner's clock
    replans: int
    optimised: int
    infeasible_replans: int
    flags: dict  # flag -> count over all replans
    trajectory: Trajectory  # every step, 3-D, with the intruders' truth
    truth: TruthLog  # the trajectory's truth log, in memory
    summary: dict  # mission.scoring.score(truth, replan_stats=...)
    waypoint_yaw_error_deg: tuple[float, ...]
    waypoint_miss_m: tuple[float, ...]
    max_cross_track_m: float  # from the guidance path, until the planner's mission end

    @property
    def min_separation_m(self) -> float | None:
        return self.summary["min_separation_m"]

    @property
    def losses_of_separation(self) -> int:
        """Loss-of-separation episodes over all intruders."""
        return self.summary["losses_of_separation"]

    @property
    def min_nfz_clearance_m(self) -> float | None:
        """Smallest signed distance to a zone boundary (< 0: inside); None without zones."""
        return self.summary["min_nfz_clearance_m"]

    @property
    def nfz_incursions(self) -> int:
        return self.summary["nfz_incursions"]

    @property
    def waypoint_reached(self) -> tuple[bool, ...]:
        """Per waypoint after the first, in order (reached in order, as scoring counts)."""
        n = self.summary["waypoints_reached"]
        return tuple(i < n for i in range(self.summary["waypoints_total"]))

    @property
    def mission_complete(self) -> bool:
        return self.summary["mission_complete"]

    @property
    def max_flown_curvature_per_m(self) -> float:
        return self.summary["max_flown_curvature_per_m"]

    @property
    def flown_length_m(self) -> float:
        """Horizontal length flown until the last waypoint was reached (all of it if never)."""
        return self.summary["flown_length_m"]


def _stack(rows: list, n: int) -> np.ndarray:
    """(T, n) from per-step rows, None -> NaN."""
    return np.array([r if r is not None else (np.nan,) * n for r in rows], dtype=float)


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
    altitude_m: float = 0.0,
    separation_band_m: float = 30.0,
    header: Mapping[str, object] | None = None,
) -> ClosedLoopResult:
    """Fly the mission from waypoint 0 (on its yaw) until complete or ``duration_s``.

    ``trace``: if a list is given, every PlanResult is appended to it (diagnostics).
    ``header``: the truth-log header to score under (default: :func:`truth_header` of this
    mission, the planner's safe radius and turn radius, ``altitude_m`` and the band)."""
    config = config or PlannerConfig()
    if use_vo is not None:
        config = replace(config, limits=replace(config.limits, use_vo=use_vo))
    lim = config.limits
    zs = zones if isinstance(zones, ZoneSet) else ZoneSet.from_specs(zones)
    traffic = intruders if isinstance(intruders, TrafficModel) else TrafficModel.of(intruders)
    if planner is None:
        planner = Planner(waypoints, zs, config, seed=seed, clock=clock)
    if header is None:
        header = truth_header(
            waypoints,
            zs,
            safe_radius_m=lim.safe_radius_m,
            min_turn_radius_m=lim.min_turn_radius_m,
            rate_hz=1.0 / dt_s,
            altitude_m=altitude_m,
            separation_band_m=separation_band_m,
        )
    gp = guidance or GuidanceParams(
        airspeed_m_s=lim.airspeed_m_s, kappa_max_per_m=lim.kappa_max_per_m
    )
    dp = DubinsParams(lim.airspeed_m_s, lim.kappa_max_per_m)
    own_down = -float(altitude_m)
    yaw0 = planner.legs[0].yaw_start_rad
    state = DubinsState(waypoints[0].north_m, waypoints[0].east_m, yaw0, 0.0)
    every = max(1, int(round(config.replan_period_s / dt_s)))
    n_steps = int(round(duration_s / dt_s))
    t_hist, own_hist, course_hist = [], [], []
    intr_hist: dict[int, list] = {}  # sensed (n, e) per step
    truth_hist: dict[int, tuple[str, list]] = {}  # (callsign, [(pos, vel) per step])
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
        truth = traffic.truth_at(now)
        present = [
            (icao, pos[:2], vel[:2])
            for icao, _, pos, vel in truth
            if abs(float(pos[2]) - own_down) <= separation_band_m
        ]
        t_hist.append(now)
        own_hist.append(state.position_m)
        course_hist.append(state.course_rad)
        for icao, p, _ in present:
            intr_hist.setdefault(icao, [None] * (len(t_hist) - 1)).append(p)
        for hist in intr_hist.values():
            if len(hist) < len(t_hist):
                hist.append(None)
        for icao, callsign, pos, vel in truth:
            rows = truth_hist.setdefault(icao, (callsign, [None] * (len(t_hist) - 1)))[1]
            rows.append((pos, vel))
        for _, rows in truth_hist.values():
            if len(rows) < len(t_hist):
                rows.append(None)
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
    n = len(t)
    traj = Trajectory(
        t_s=t,
        own_ned_m=np.column_stack([own, np.full(n, own_down)]),
        own_vel_ned_m_s=lim.airspeed_m_s
        * np.column_stack([np.cos(course), np.sin(course), np.zeros(n)]),
        course_rad=course,
        airspeed_m_s=np.full(n, lim.airspeed_m_s),
        intruders={
            icao: IntruderTruth(
                callsign,
                _stack([r and r[0] for r in rows], 3),
                _stack([r and r[1] for r in rows], 3),
            )
            for icao, (callsign, rows) in truth_hist.items()
        },
    )
    log = truth_log(header, traj)
    replan_stats = {
        "replans": len(replan_ms),
        "infeasible_replans": infeasible,
        "replan_ms": replan_ms,
    }
    summary = score(log, replan_stats=replan_stats)
    miss, yaw_err = waypoint_passes(t, own, course, waypoints, summary["waypoint_reached_s"])
    return ClosedLoopResult(
        t_s=t,
        own_m=own,
        course_rad=course,
        intruders_m={i: _stack(h, 2) for i, h in intr_hist.items()},
        replan_ms=np.array(replan_ms),
        replans=len(replan_ms),
        optimised=optimised,
        infeasible_replans=infeasible,
        flags=flags,
        trajectory=traj,
        truth=log,
        summary=summary,
        waypoint_yaw_error_deg=yaw_err,
        waypoint_miss_m=miss,
        max_cross_track_m=xtrack,
    )


def run_scenario(scenario: object, *, use_vo: bool = True, seed: int = 0, **kw) -> ClosedLoopResult:
    """Closed loop from a ``mission.scenario.Scenario``, scored under the truth-log header the
    SITL writes for it (``header_from_scenario``).

    The loop is planar at the scenario altitude: an intruder exists for the planner only while
    its altitude is within ``separation_band_m`` of ours; scoring applies the same band."""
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
            float(w.acceptance_radius_m),
        )
        for w in scenario.mission
    ]
    kw.setdefault("duration_s", float(scenario.duration_s))
    dt_s = float(kw.pop("dt_s", 0.02))
    config = kw.pop("config", None) or PlannerConfig(limits=limits)
    return run_closed_loop(
        wps,
        scenario.traffic,
        scenario.no_fly_zones,
        config,
        seed=seed,
        dt_s=dt_s,
        altitude_m=float(scenario.altitude_m),
        separation_band_m=float(scenario.separation_band_m),
        header=header_from_scenario(scenario, 1.0 / dt_s),
        **kw,
    )


def wall_clock() -> float:
    return time.perf_counter()
