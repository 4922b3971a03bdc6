"""``swerve fly`` wiring: open the link, learn the mission, build the planner, run the loops.

Inputs: the parsed command line (:mod:`companion.fly.cli`). Outputs: the exit code, the tlog,
the planner log (JSON Lines) and the status line on stderr. State: the open link, logs and
planner worker for the lifetime of the process; all closed and flushed on the way out,
including on SIGINT/SIGTERM (which set a stop flag the loop checks every poll).
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path

__all__ = ["AircraftSettings", "fly", "resolve_settings"]


@dataclass(frozen=True)
class AircraftSettings:
    airspeed_m_s: float
    min_turn_radius_m: float
    safe_radius_m: float
    view_range_m: float
    vertical_band_m: float


def resolve_settings(args, scenario) -> AircraftSettings:
    """CLI options override the scenario's values, which override the defaults."""
    base = {
        "airspeed_m_s": 23.0,
        "min_turn_radius_m": 100.0,
        "safe_radius_m": 50.0,
        "view_range_m": 1500.0,
        "vertical_band_m": 30.0,
    }
    if scenario is not None:
        base.update(
            airspeed_m_s=scenario.aircraft.airspeed_m_s,
            min_turn_radius_m=scenario.aircraft.min_turn_radius_m,
            safe_radius_m=scenario.aircraft.safe_radius_m,
            view_range_m=scenario.sensing.range_m,
            vertical_band_m=scenario.separation_band_m,
        )
    for key, opt in (
        ("airspeed_m_s", "airspeed"),
        ("min_turn_radius_m", "min_turn_radius"),
        ("safe_radius_m", "safe_radius"),
        ("view_range_m", "view_range"),
        ("vertical_band_m", "vertical_band"),
    ):
        value = getattr(args, opt, None)
        if value is not None:
            if not value > 0:
                raise ValueError(f"--{opt.replace('_', '-')} must be > 0, got {value}")
            base[key] = float(value)
    return AircraftSettings(**base)


def _err(text: str) -> None:
    print(f"swerve fly: {text}", file=sys.stderr, flush=True)


def fly(args) -> int:  # noqa: C901 - linear start-up sequence
    from companion.fly.runner import FlyConfig, Runner
    from companion.fly.source import load_flight_plan, wait_home
    from companion.guidance.vector_field import GuidanceParams
    from companion.link import Link, LinkConfig, LinkError, LinkTimeout, open_port
    from companion.logs import PlannerLog, TlogWriter
    from companion.setpoints import SetpointConfig
    from companion.takeover import TakeoverConfig
    from companion.tracker import TrackerConfig

    t_start = time.monotonic()

    def since() -> str:
        return f"[{time.monotonic() - t_start:.1f} s]"

    scenario = None
    if args.scenario:
        from mission.scenario import ScenarioError, builtin_names, load_builtin, load_scenario

        try:
            if not Path(args.scenario).exists() and args.scenario in builtin_names():
                scenario = load_builtin(args.scenario)
            else:
                scenario = load_scenario(args.scenario)
        except (ScenarioError, OSError) as exc:
            _err(str(exc))
            return 2
    try:
        settings = resolve_settings(args, scenario)
        config = FlyConfig(
            setpoints=SetpointConfig(
                scheme=args.setpoint,
                rate_hz=args.setpoint_rate,
                carrot_distance_m=args.carrot_distance,
            ),
            takeover=TakeoverConfig(takeover=args.takeover, on_complete=args.on_complete),
            tracker=TrackerConfig(
                own_icao=args.own_icao,
                expiry_s=args.track_expiry,
                view_range_m=settings.view_range_m,
                vertical_band_m=settings.vertical_band_m,
            ),
            guidance=GuidanceParams(
                airspeed_m_s=settings.airspeed_m_s,
                kappa_max_per_m=1.0 / settings.min_turn_radius_m,
            ),
            replan_period_s=args.replan_period,
        )
        link_config = LinkConfig(sysid=args.sysid)
    except ValueError as exc:
        _err(str(exc))
        return 2

    from companion.process import configure_planner_process

    configure_planner_process(responsive_io=True)
    planner_options = dict(
        use_vo=not args.no_vo,
        seed=args.seed,
        deadline_s=args.planner_deadline if args.planner_deadline > 0 else None,
        offline_evals=args.offline_evals,
    )
    prebuilt = None
    if args.preplan:
        if scenario is None:
            _err("--preplan needs --scenario (the start and mission to plan from)")
            return 2
        from companion.fly.plan import plan_from_scenario
        from companion.fly.planning import build_plan_source

        w0, w1 = scenario.mission[0], scenario.mission[1]
        course0 = (
            math.radians(w0.yaw_deg)
            if w0.yaw_deg is not None
            else math.atan2(w1.east_m - w0.east_m, w1.north_m - w0.north_m)
        )
        prebuilt = build_plan_source(plan_from_scenario(scenario), settings, **planner_options)
        prebuilt.prebuild(w0.north_m, w0.east_m, course0)
        _err(f"initial path ready (planned from the scenario start) {since()}")

    log_dir = Path(args.log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    tlog = TlogWriter(args.tlog or log_dir / "fly.tlog")
    planner_log = PlannerLog(log_dir / "planner.jsonl")
    stop = threading.Event()
    stopped_by: list[int] = []

    def on_signal(signum, _frame):
        stopped_by.append(signum)
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    link = None
    runner = None
    try:
        try:
            link = Link(lambda: open_port(args.connect), config=link_config, tlog=tlog)
            link.wait_heartbeat(args.heartbeat_timeout)
        except LinkTimeout as exc:
            _err(f"{exc}; is the autopilot running and is {args.connect!r} the right URL?")
            return 1
        except LinkError as exc:
            _err(str(exc))
            return 1
        origin = scenario.origin if scenario is not None else None
        runner = Runner(link, config, origin=origin, planner_log=planner_log)
        _err(f"connected to system {link.target_system} on {args.connect} {since()}")
        try:
            if origin is None or args.mission == "vehicle":
                wait_home(link, runner, timeout_s=max(10.0, args.heartbeat_timeout))
            home = runner.assembler.home
            origin = runner.assembler.origin
            home_alt = home.alt_amsl_m if home is not None else origin.alt_amsl_m
            plan = load_flight_plan(args.mission, link, runner, origin, home_alt)
        except (LinkError, OSError) as exc:
            _err(f"cannot get the mission: {exc}")
            return 1
        except ValueError as exc:  # bad files (MissionFileError, ScenarioError), empty mission
            _err(str(exc))
            return 1 if args.mission == "vehicle" else 2
        except Exception as exc:  # MissionTimeout / MissionRejected from the transfer
            _err(f"mission download failed: {exc}")
            return 1
        from companion.fly.source import read_params

        params = read_params(
            link, ("NAVL1_PERIOD", "NAVL1_DAMPING", "WP_LOITER_RAD"), runner.handle
        )
        tuning = {
            "l1_period_s": params.get("NAVL1_PERIOD"),
            "l1_damping": params.get("NAVL1_DAMPING"),
            "loiter_radius_m": abs(params["WP_LOITER_RAD"]) if "WP_LOITER_RAD" in params else None,
        }
        tuning = {k: v for k, v in tuning.items() if v is not None and v > 0}
        if tuning:
            runner.config = replace(
                runner.config, setpoints=replace(runner.config.setpoints, **tuning)
            )
        _err(f"autopilot tuning: {params or 'not readable, ArduPlane defaults assumed'} {since()}")
        if scenario is not None:
            from companion.fly.plan import with_yaws_from

            plan = with_yaws_from(plan, scenario)
            if plan.source == "vehicle" and scenario.no_fly_zones:
                # the scenario's zones are known no-fly zones too (a vehicle fence may lack them)
                plan = replace(plan, zones=tuple(plan.zones) + tuple(scenario.no_fly_zones))
        if plan.origin != runner.assembler.origin:
            _err(f"note: {plan.source} has its own origin; using it for the local frame")
            home = runner.assembler.home
            runner.assembler = type(runner.assembler)(plan.origin)
            runner.assembler.home = home
        _err(
            f"mission from {plan.source}: {len(plan.waypoints)} waypoints, "
            f"{len(plan.zones)} no-fly zones (origin: {runner.assembler.origin_source}) {since()}"
        )
        try:
            from companion.fly.planning import build_plan_source
        except ImportError as exc:
            _err(f"the replanner is not available in this build: {exc}")
            return 1
        planner = prebuilt or build_plan_source(plan, settings, **planner_options)
        runner.start(plan, planner)
        started = time.monotonic()
        runner.run(stop)
        summary = {
            "event": "exit",
            "phase": runner.takeover.phase.value,
            "signal": stopped_by[0] if stopped_by else None,
            "wall_s": round(time.monotonic() - started, 3),
            "counters": dict(runner.counters),
            "link": dict(link.counters),
            "tracker": dict(runner.tracker.counters),
        }
        planner_log.write(summary)
        _err(f"stopped: {runner.takeover.phase.value} ({json.dumps(summary['counters'])})")
        if stopped_by or runner.done:
            return 0
        return 1
    finally:
        if runner is not None:
            runner.close()
        if link is not None:
            link.close()
        tlog.close()
        planner_log.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
