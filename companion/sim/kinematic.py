"""Deterministic kinematic closed loop: Dubins aircraft + vector-field guidance + online planner.

Inputs: waypoints, no-fly zones, intruders (in-code :class:`~companion.sim.traffic.Intruder` s or
scenario ``TrafficSpec`` s), a :class:`~companion.planning.planner.PlannerConfig`, the duration
and the step sizes. Output: a :class:`ClosedLoopResult` (the flown trajectory, intruder
trajectories, per-replan statistics and the outcome). Rates: aircraft and guidance at
1 / dt_s (default 50 Hz), planner every t_s (0.1 s) of simulated time, traffic sensed perfectly
at every replan (position and velocity valid at that instant) unless a ``sensor`` applies the
scenario's sensing model (:mod:`companion.sim.sensing`). State: all inside one call; the
planner's clock is injected (default: a clock that does not advance, so runs repeat bit for bit
and no deadline truncates the optimiser; pass ``time.perf_counter`` to measure replan times).

The loop is level at ``altitude_m``: ownship down is ``-altitude_m`` and an intruder is sensed
(for the planner, and in ``intruders_m``) only while its down is within ``separation_band_m``
of ours (only the ap-avoidance climb/descend action changes the ownship altitude, at a
constant rate). Campaign arms (``run_scenario(scenario, arm=...)``): ``swerve``, ``no-vo``,
``unmitigated`` (the planner is handed no traffic) and ``ap-avoidance`` (ArduPlane's
AP_Avoidance model of :mod:`companion.sim.ap_avoidance` may take the aircraft over at 10 Hz).
Intruder truth is computed for the whole time grid up front (:meth:`TrafficModel.truth_grid`).
The outcome is scored by ``mission.scoring`` from the truth log of every step
(:mod:`companion.sim.outcome`), with the header a SITL flight of the same mission writes, so
losses of separation (episodes), incursions and waypoints reached mean what they mean for a
SITL flight.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from companion.guidance.kernels import fly as fly_steps
from companion.guidance.vector_field import (
    NEW_PATH_HINT,
    GuidanceParams,
    PathTable,
    fly_params,
    guidance_command,
)
from companion.planning.initial_path import Waypoint
from companion.planning.planner import Planner, PlannerConfig
from companion.sim.ap_avoidance import UPDATE_PERIOD_S, ApAvoidance, AvoidanceParams
from companion.sim.dubins import DubinsParams, DubinsState, dubins_step
from companion.sim.outcome import (
    IntruderTruth,
    Trajectory,
    max_deviation_m,
    truth_header,
    truth_log,
    waypoint_passes,
)
from companion.sim.traffic import TrafficModel
from companion.state import Track, VehicleState
from mission.scoring import score
from mission.truth import TruthLog, header_from_scenario
from mission.zones import ZoneSet

__all__ = ["ARMS", "ClosedLoopResult", "run_closed_loop", "run_scenario", "frozen_clock"]

ARMS = ("swerve", "no-vo", "unmitigated", "ap-avoidance")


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
    max_deviation_m: float = 0.0  # from the nominal fly-by path (outcome.max_deviation_m)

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


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _field_turn_rate(
    point: np.ndarray, course: float, centre: np.ndarray | None, radius: float, gp
) -> float:
    """Turn rate for a clockwise loiter circle (``centre``, ``radius``): the vector field of the
    path guidance (same gains) on the circle, with its curvature as feed-forward."""
    d = point - centre
    r = math.hypot(d[0], d[1])
    if r < 1e-9:
        d, r = np.array([1.0, 0.0]), 1e-9
    out = d / r
    tan = np.array([-out[1], out[0]])  # clockwise (course increasing) around the centre
    dist = abs(r - radius)
    normal = -out if r > radius else out
    g = (2.0 / math.pi) * math.atan(gp.k_f_per_m * dist)
    h = math.sqrt(max(1.0 - g * g, 0.0))
    phi = g * normal + h * tan
    psi_r = math.atan2(phi[1], phi[0])
    omega = gp.airspeed_m_s / radius * h + gp.k_psi_per_s * _wrap(psi_r - course)
    lim = gp.airspeed_m_s * gp.kappa_max_per_m
    return min(max(omega, -lim), lim)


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
    plan_traffic: bool = True,
    avoidance: ApAvoidance | None = None,
    latency_clock: Callable[[], float] | None = None,
    sensor: object | None = None,
    start_pose: tuple[float, float, float] | None = None,
) -> ClosedLoopResult:
    """Fly the mission from waypoint 0 (on its yaw) until complete or ``duration_s``.

    ``start_pose``: (north_m, east_m, course_rad) where the aircraft is at t = 0 instead (a
    planner built from somewhere else: a takeover or a restart from a stale pose).

    ``trace``: if a list is given, every PlanResult is appended to it (diagnostics).
    ``header``: the truth-log header to score under (default: :func:`truth_header` of this
    mission, the planner's safe radius and turn radius, ``altitude_m`` and the band).
    ``plan_traffic``: False hands the planner no traffic (the ``unmitigated`` arm: the mission
    as planned, zones still respected). ``avoidance``: an :class:`ApAvoidance` that may take the
    aircraft over at 10 Hz (the ``ap-avoidance`` arm, see :func:`run_scenario`).
    ``latency_clock`` (e.g. ``time.perf_counter``): ``replan_ms`` is each ``Planner.step``
    timed with it (wall latency) instead of the planner's own ``elapsed_s``; the summary then
    carries no replan latency figures (``replan_ms_p50``/``p99`` None), so that it stays a pure
    function of the inputs. ``sensor`` (a :class:`companion.sim.sensing.SensedTraffic`): the
    planner gets its tracks (reports with the scenario's noise, latency and dropouts, through
    the tracker) instead of the truth at every replan."""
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
    mission_down = -float(altitude_m)
    own_down = mission_down
    if start_pose is None:
        start_pose = (waypoints[0].north_m, waypoints[0].east_m, planner.legs[0].yaw_start_rad)
    state = DubinsState(*(float(x) for x in start_pose), 0.0)
    every = max(1, int(round(config.replan_period_s / dt_s)))
    avoid_every = max(1, int(round(UPDATE_PERIOD_S / dt_s)))
    n_steps = int(round(duration_s / dt_s))
    t_grid = np.arange(n_steps + 1) * dt_s
    grid = traffic.truth_grid(t_grid)
    icaos = [icao for icao, _, _, _ in grid]
    all_pos = np.array([pos for _, _, pos, _ in grid]).reshape(len(grid), n_steps + 1, 3)
    all_vel = np.array([vel for _, _, _, vel in grid]).reshape(len(grid), n_steps + 1, 3)
    view2 = lim.view_range_m**2
    own_rows = np.empty((n_steps + 1, 2))
    down_rows = np.empty(n_steps + 1)
    course_rows = np.empty(n_steps + 1)
    replan_ms, flags = [], {}
    infeasible = optimised = 0
    table = None
    hint = None
    xtrack = 0.0
    complete = False
    stop_at = n_steps
    mode = "AUTO"  # ap-avoidance: AUTO (mission), AVOID_ADSB (guided point), DIRECT (resumed)
    guided = guided_alt = None
    direct_wp = None
    vd_now = 0.0
    loiter_r = max(60.0, lim.min_turn_radius_m)  # WP_LOITER_RAD 60 m, at least our turn radius
    gargs = fly_params(gp)
    k = 0
    while True:
        if k > stop_at or k > n_steps:
            k -= 1
            break
        now = k * dt_s
        own_rows[k] = (state.north_m, state.east_m)
        down_rows[k] = own_down
        course_rows[k] = state.course_rad
        v_ne = lim.airspeed_m_s * np.array([np.cos(state.course_rad), np.sin(state.course_rad)])
        if avoidance is not None and k % avoid_every == 0 and not complete:
            heard = [
                (icao, pos[k], vel[k])
                for icao, _, pos, vel in grid
                if pos[k, 0] == pos[k, 0]
                and (pos[k, 0] - state.north_m) ** 2 + (pos[k, 1] - state.east_m) ** 2 <= view2
            ]
            cmd_av = avoidance.update(
                now,
                np.array([state.north_m, state.east_m, own_down]),
                np.array([v_ne[0], v_ne[1], vd_now]),
                heard,
            )
            if cmd_av.mode == "AVOID_ADSB":
                mode, guided, guided_alt = "AVOID_ADSB", cmd_av.guided_ne_m, cmd_av.guided_alt_m
            elif mode == "AVOID_ADSB":  # recovered into AUTO: direct to the current waypoint
                mode, guided_alt = "DIRECT", None
                direct_wp = planner.progress.next_waypoint
                w = waypoints[direct_wp]
                table = PathTable.from_points(
                    np.array([[state.north_m, state.east_m], [w.north_m, w.east_m]])
                )
                hint = None
        if k % every == 0 and not complete and mode != "AVOID_ADSB":
            own = VehicleState(
                now, state.north_m, state.east_m, 0.0, float(v_ne[0]), float(v_ne[1])
            )
            tracks = []
            if plan_traffic and sensor is not None:
                tracks = sensor.tracks(now, (state.north_m, state.east_m, own_down))
            elif plan_traffic:
                p_k, v_k = all_pos[:, k], all_vel[:, k]  # (I, 3) every intruder at step k
                heard = (p_k[:, 0] == p_k[:, 0]) & (
                    np.abs(p_k[:, 2] - own_down) <= separation_band_m
                )
                tracks = [
                    Track.level(icaos[i], now, p_k[i, 0], p_k[i, 1], v_k[i, 0], v_k[i, 1])
                    for i in heard.nonzero()[0].tolist()
                ]
            if latency_clock is None:
                res = planner.step(own, tracks, now)
                replan_ms.append(1e3 * res.elapsed_s)
            else:
                w0 = latency_clock()
                res = planner.step(own, tracks, now)
                replan_ms.append(1e3 * (latency_clock() - w0))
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
            if mode == "DIRECT":
                w = waypoints[direct_wp]
                near = math.hypot(state.north_m - w.north_m, state.east_m - w.east_m)
                if res.next_waypoint > direct_wp or near <= w.acceptance_radius_m:
                    mode, table = "AUTO", None
            if mode == "AUTO" and (table is None or res.changed):
                table = PathTable.from_curves(res.path)
                hint = NEW_PATH_HINT
        target_down = mission_down if guided_alt is None else -float(guided_alt)
        if mode != "AVOID_ADSB" and (avoidance is None or own_down == target_down):
            # the steps up to the next replan or avoidance update on this path, compiled
            end = min(stop_at, n_steps) + 1
            end = min(end, k + every - k % every)
            if avoidance is not None:
                end = min(end, k + avoid_every - k % avoid_every)
            n_e, e_e, c_e, hint, far = fly_steps(
                *table.arrays(),
                state.north_m,
                state.east_m,
                state.course_rad,
                -1 if hint is None else hint,
                k,
                end,
                dt_s,
                *gargs,
                dp.airspeed_m_s,
                dp.max_turn_rate_rad_s,
                own_rows,
                course_rows,
            )
            down_rows[k + 1 : end] = own_down
            if not complete and mode == "AUTO":
                xtrack = max(xtrack, far)
            vd_now = 0.0
            state = DubinsState(n_e, e_e, c_e, state.t_s + (end - k) * dt_s)
            k = end
            continue
        if mode == "AVOID_ADSB":
            pos = np.array([state.north_m, state.east_m])
            to = np.asarray(guided) - pos
            if math.hypot(to[0], to[1]) <= loiter_r:
                omega = _field_turn_rate(pos, state.course_rad, np.asarray(guided), loiter_r, gp)
            else:
                bearing = math.atan2(to[1], to[0])
                lim_w = lim.airspeed_m_s * lim.kappa_max_per_m
                omega = min(max(gp.k_psi_per_s * _wrap(bearing - state.course_rad), -lim_w), lim_w)
        else:
            cmd = guidance_command(table, state.position_m, state.course_rad, gp, hint)
            hint = cmd.index
            omega = cmd.turn_rate_rad_s
            if not complete and mode == "AUTO":
                xtrack = max(xtrack, cmd.distance_m)
        if avoidance is not None and own_down != target_down:
            p_av = avoidance.p
            step = target_down - own_down  # > 0: descend
            step = (
                min(step, p_av.sink_rate_m_s * dt_s)
                if step > 0
                else max(step, -p_av.climb_rate_m_s * dt_s)
            )
            own_down += step
            vd_now = step / dt_s
        else:
            vd_now = 0.0
        state = dubins_step(state, omega, dt_s, dp)
        k += 1
    n = k + 1
    t = t_grid[:n]
    own = own_rows[:n]
    down = down_rows[:n]
    course = course_rows[:n]
    traj = Trajectory(
        t_s=t,
        own_ned_m=np.column_stack([own, down]),
        own_vel_ned_m_s=np.column_stack(
            [
                lim.airspeed_m_s * np.cos(course),
                lim.airspeed_m_s * np.sin(course),
                np.diff(down, append=down[-1]) / dt_s,
            ]
        ),
        course_rad=course,
        airspeed_m_s=np.full(n, lim.airspeed_m_s),
        intruders={
            icao: IntruderTruth(callsign, pos[:n], vel[:n])
            for icao, callsign, pos, vel in grid
            if np.isfinite(pos[:n, 0]).any()
        },
    )
    log = truth_log(header, traj)
    replan_stats = {
        "replans": len(replan_ms),
        "infeasible_replans": infeasible,
        "replan_ms": replan_ms if latency_clock is None else None,
    }
    summary = score(log, replan_stats=replan_stats)
    miss, yaw_err = waypoint_passes(t, own, course, waypoints, summary["waypoint_reached_s"])
    sensed = {}
    for icao, _, pos, _ in grid:
        inband = np.isfinite(pos[:n, 0]) & (np.abs(pos[:n, 2] - down) <= separation_band_m)
        if inband.any():
            sensed[icao] = np.where(inband[:, None], pos[:n, :2], np.nan)
    return ClosedLoopResult(
        t_s=t,
        own_m=own,
        course_rad=course,
        intruders_m=sensed,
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
        max_deviation_m=max_deviation_m(
            own, waypoints, lim.min_turn_radius_m, summary["waypoint_reached_s"], t
        ),
    )


def scenario_limits(scenario: object, *, use_vo: bool = True):
    """The :class:`~companion.planning.problem.PlanningLimits` a scenario's aircraft and
    sensing range give (what :func:`run_scenario` plans with)."""
    from companion.planning.problem import PlanningLimits

    ac = scenario.aircraft
    return PlanningLimits(
        airspeed_m_s=float(ac.airspeed_m_s),
        min_turn_radius_m=float(ac.min_turn_radius_m),
        safe_radius_m=float(ac.safe_radius_m),
        view_range_m=float(getattr(getattr(scenario, "sensing", None), "range_m", 1500.0)),
        use_vo=use_vo,
    )


def run_scenario(scenario: object, *, arm: str = "swerve", seed: int = 0, **kw) -> ClosedLoopResult:
    """Fly ``scenario`` (a ``mission.scenario.Scenario``) with one arm of a campaign, scored
    under the truth-log header the SITL writes for it (``header_from_scenario``).

    Arms (:data:`ARMS`), all flown by this loop from the same start:

    - ``swerve``: the planner as shipped (VO on);
    - ``no-vo``: the plain replanner (``use_vo=False``: intruders avoided where they are now);
    - ``unmitigated``: no avoidance -- the planner is handed no traffic, so the mission is flown
      as planned (its initial path; the zones are still respected as planned);
    - ``ap-avoidance``: the unmitigated mission with ArduPlane's AP_Avoidance model
      (:mod:`companion.sim.ap_avoidance`, ``AVD_F_ACTION`` 3 move horizontally unless
      ``ap_params`` says otherwise) taking over at 10 Hz; in AVOID_ADSB the aircraft steers at
      the guided point (loiters on it within max(60 m, turn radius)), on recovery it flies direct
      from where it is to the current waypoint and then the mission again.

    Deterministic for the same inputs: the planner's clock is frozen unless ``clock=`` is given
    (its optimiser is bounded by its evaluation budget, never by wall time); ``replan_ms``
    holds each replan's wall latency (``time.perf_counter``, measured, not part of the summary,
    whose ``replan_ms_p50``/``p99`` are None) unless ``latency_clock=None`` is passed.
    ``use_vo=`` (older callers) picks ``swerve``/``no-vo``.
    The loop is planar at the scenario altitude (the ap-avoidance climb/descend action changes
    the ownship altitude): an intruder exists for the planner only while its altitude is within
    ``separation_band_m`` of ours; scoring applies the same band. Sensing (``sensing=``):
    ``"auto"`` (default) applies the scenario's sensing model when it has noise, latency or
    dropouts (:mod:`companion.sim.sensing`: ADS-B reports at its rate through the tracker, as
    in a flight) and otherwise hands the planner the truth at every replan (its range applies;
    for constant-velocity traffic a perfect report predicted by the tracker is the truth);
    ``"model"`` always applies it, ``"truth"`` never. The ap-avoidance model hears the truth
    within range."""

    use_vo = kw.pop("use_vo", None)
    if use_vo is not None and arm == "swerve":
        arm = "swerve" if use_vo else "no-vo"
    if arm not in ARMS:
        raise ValueError(f"run_scenario: unknown arm {arm!r}; arms: {', '.join(ARMS)}")
    ap_params = kw.pop("ap_params", None)
    sensing = kw.pop("sensing", "auto")
    if sensing not in ("auto", "model", "truth"):
        raise ValueError(f"run_scenario: sensing must be auto, model or truth, not {sensing!r}")
    kw.setdefault("latency_clock", time.perf_counter)
    limits = scenario_limits(scenario, use_vo=arm != "no-vo")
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
    if arm in ("unmitigated", "ap-avoidance"):
        kw["plan_traffic"] = False
    sens = getattr(scenario, "sensing", None)
    if arm in ("swerve", "no-vo") and sens is not None and scenario.traffic:
        from companion.sim.sensing import SensedTraffic, imperfect

        if sensing == "model" or (sensing == "auto" and imperfect(sens)):
            kw.setdefault(
                "sensor",
                SensedTraffic(
                    scenario.traffic,
                    sens,
                    scenario.origin,
                    separation_band_m=float(scenario.separation_band_m),
                    view_range_m=float(sens.range_m),
                ),
            )
    if arm == "ap-avoidance":
        home = float(scenario.origin.alt_amsl_m)
        kw.setdefault("avoidance", ApAvoidance(ap_params or AvoidanceParams(home_amsl_m=home)))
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
