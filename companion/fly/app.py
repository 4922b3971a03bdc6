"""``swerve fly`` wiring: open the link, start up (:mod:`companion.fly.startup`), build the
replanner and the runner once from the start-up's value, run the loops.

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
from dataclasses import fields
from pathlib import Path

from companion.fly.replanner import AircraftSettings

__all__ = ["fly", "resolve_autopilot", "resolve_settings", "setpoint_config"]

AUTOPILOT_CHOICES = ("auto", "ardupilot", "px4")


def resolve_autopilot(requested: str, heartbeat_autopilot: int | None) -> str:
    """``"ardupilot"`` or ``"px4"``: the ``--autopilot`` given, or for ``auto`` the one the
    vehicle's HEARTBEAT.autopilot names (:func:`mission.conventions.autopilot_name`).
    ValueError (with the reason) when auto finds neither, or when the one given contradicts
    a HEARTBEAT that names the other (an unknown autopilot may be forced to either)."""
    from mission.conventions import AUTOPILOTS, autopilot_name

    if requested not in AUTOPILOT_CHOICES:
        raise ValueError(f"--autopilot must be one of {', '.join(AUTOPILOT_CHOICES)}")
    seen = None if heartbeat_autopilot is None else autopilot_name(heartbeat_autopilot)
    known = ", ".join(f"{name} {value}" for name, value in AUTOPILOTS.items())
    if requested == "auto":
        if seen is None:
            raise ValueError(
                f"--autopilot auto: the vehicle's HEARTBEAT.autopilot is {heartbeat_autopilot}, "
                f"neither ArduPilot nor PX4 (MAV_AUTOPILOT {known}); give --autopilot "
                "ardupilot or --autopilot px4 to fly it as one"
            )
        return seen
    if seen is not None and seen != requested:
        raise ValueError(
            f"--autopilot {requested}: the vehicle's HEARTBEAT says it is {seen} "
            f"(autopilot {heartbeat_autopilot}); use --autopilot {seen} or auto"
        )
    return requested


def setpoint_config(args, autopilot: str):
    """The :class:`companion.setpoints.SetpointConfig` for ``autopilot``: ``--setpoint`` (or
    the autopilot's default scheme), ``--setpoint-rate`` (or the scheme's default rate),
    ``--carrot-distance``. ValueError for a scheme the autopilot is not commanded with."""
    from companion.setpoints import AUTOPILOT_SCHEMES, DEFAULT_RATE_HZ, SetpointConfig

    allowed = AUTOPILOT_SCHEMES[autopilot]
    scheme = args.setpoint if args.setpoint is not None else allowed[0]
    if scheme not in allowed:
        raise ValueError(f"--setpoint {scheme} is not for {autopilot} (use {' or '.join(allowed)})")
    rate = args.setpoint_rate if args.setpoint_rate is not None else DEFAULT_RATE_HZ[scheme]
    return SetpointConfig(scheme=scheme, rate_hz=rate, carrot_distance_m=args.carrot_distance)


def resolve_settings(args, scenario) -> AircraftSettings:
    """CLI options override the scenario's values, which override the defaults."""
    base = {f.name: f.default for f in fields(AircraftSettings)}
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


def resync_after_reboot(
    runner, *, vehicle_mission: bool, scenario, rebuild, say, timeout_s: float = 10.0
) -> list:
    """Re-read home and (for a vehicle mission) the mission after an autopilot reboot, pumping
    the runner's link; when the mission's waypoints changed, the runner flies the new plan
    (``rebuild`` makes its plan source). Returns the values decoded meanwhile. Raises the
    link's / transfer's errors (the runner counts them and keeps its plan)."""
    from companion.fly.flight_plan import plan_from_mission, with_yaws_from
    from companion.link import HomeWait, converse, download
    from mission.conventions import MISSION_TYPE_MISSION

    link, decoder = runner.link, runner.decoder
    backlog: list = []
    converse(
        link, decoder, HomeWait(decoder, new=True), backlog.append, poll_s=0.05, timeout_s=timeout_s
    )
    home = decoder.home
    say(f"autopilot rebooted: home re-read ({home.lat_deg:.7f}, {home.lon_deg:.7f})")
    if not vehicle_mission:
        return backlog
    items = download(link, decoder, MISSION_TYPE_MISSION, backlog.append, timeout_s=timeout_s)
    plan = plan_from_mission(
        items,
        decoder.origin,
        home.alt_amsl_m,
        None,
        source="vehicle",
        home_item=runner.config.autopilot != "px4",
    )
    old = runner.plan
    same = len(plan.waypoints) == len(old.waypoints) and all(
        abs(a.north_m - b.north_m) < 0.5 and abs(a.east_m - b.east_m) < 0.5
        for a, b in zip(plan.waypoints, old.waypoints, strict=True)
    )
    if same:
        say(f"autopilot rebooted: mission re-read, unchanged ({len(plan.waypoints)} waypoints)")
        return backlog
    if scenario is not None:
        plan = with_yaws_from(plan, scenario)
    from dataclasses import replace

    runner.plan = replace(plan, zones=old.zones)
    runner.planner = rebuild(runner.plan)
    runner.table = runner.outcome = None
    say(f"autopilot rebooted: mission re-read, changed ({len(plan.waypoints)} waypoints)")
    return backlog


def _err(text: str) -> None:
    print(f"swerve fly: {text}", file=sys.stderr, flush=True)


def _signing(args):
    """The link's :class:`mission.signing.Signing` from ``--signing-key`` (None without one);
    ValueError for a bad key file or ``--allow-unsigned`` entry."""
    from mission.signing import Signing, load_key, parse_allow_unsigned

    allow = parse_allow_unsigned(getattr(args, "allow_unsigned", None))
    path = getattr(args, "signing_key", None)
    if path is None:
        return None
    return Signing(load_key(path), clock=time.time, allow_unsigned=allow)


def fly(args) -> int:  # noqa: C901 - linear start-up sequence
    from companion.fly.replanner import PlannerOptions, build_plan_source
    from companion.fly.runner import FlyConfig, Runner
    from companion.fly.startup import start_up
    from companion.guidance.vector_field import GuidanceParams
    from companion.link import Link, LinkConfig, LinkError, LinkTimeout, open_port
    from companion.logs import PlannerLog, TlogWriter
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
    requested = getattr(args, "autopilot", "auto") or "auto"
    # until the heartbeat says (auto): the autopilot the setpoint options are for
    provisional = requested
    if requested == "auto":
        provisional = "px4" if args.setpoint == "offboard" else "ardupilot"
    try:
        settings = resolve_settings(args, scenario)
        # an autopilot given: its setpoint options are checked before connecting
        config = FlyConfig(
            setpoints=setpoint_config(args, provisional),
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
            lockstep=getattr(args, "lockstep", False),
            autopilot=provisional,
        )
        link_config = LinkConfig(sysid=args.sysid)
        signing = _signing(args)
    except ValueError as exc:  # mission.signing.SigningKeyError names the file and the reason
        _err(str(exc))
        return 2

    from companion.process import configure_planner_process

    configure_planner_process(responsive_io=True)
    from companion.warmup import warm_kernels

    warm_s = warm_kernels()  # before the link: no first-call compile inside the flight
    _err(f"compiled kernels ready in {warm_s:.1f} s {since()}")
    options = PlannerOptions(
        use_vo=not args.no_vo,
        seed=args.seed,
        # lockstep: decisions must not depend on the machine's speed, so no wall-clock stop
        deadline_s=None if config.lockstep or args.planner_deadline <= 0 else args.planner_deadline,
        offline_evals=args.offline_evals,
    )
    prebuilt = None
    if args.preplan:
        if scenario is None:
            _err("--preplan needs --scenario (the start and mission to plan from)")
            return 2
        from companion.fly.flight_plan import plan_from_scenario

        w0, w1 = scenario.mission[0], scenario.mission[1]
        course0 = (
            math.radians(w0.yaw_deg)
            if w0.yaw_deg is not None
            else math.atan2(w1.east_m - w0.east_m, w1.north_m - w0.north_m)
        )
        prebuilt = build_plan_source(plan_from_scenario(scenario), settings, options)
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
            link = Link(
                lambda: open_port(args.connect), config=link_config, tlog=tlog, signing=signing
            )
            link.wait_heartbeat(args.heartbeat_timeout)
        except LinkTimeout as exc:
            _err(f"{exc}; is the autopilot running and is {args.connect!r} the right URL?")
            return 1
        except LinkError as exc:
            _err(str(exc))
            return 1
        try:
            autopilot = resolve_autopilot(requested, link.autopilot_id)
            if autopilot != config.autopilot:
                from dataclasses import replace

                config = replace(
                    config, autopilot=autopilot, setpoints=setpoint_config(args, autopilot)
                )
        except ValueError as exc:
            _err(str(exc))
            return 2
        _err(
            f"connected to system {link.target_system} on {args.connect} ({autopilot}, "
            f"{config.setpoints.scheme} setpoints at {config.setpoints.rate_hz:g} Hz) {since()}"
        )
        try:
            setup = start_up(
                link,
                config,
                mission=args.mission,
                scenario=scenario,
                home_timeout_s=max(10.0, args.heartbeat_timeout),
                say=lambda text: _err(f"{text} {since()}"),
            )
        except (LinkError, OSError) as exc:
            _err(f"cannot get the mission: {exc}")
            return 1
        except ValueError as exc:  # bad files (MissionFileError, ScenarioError), empty mission
            _err(str(exc))
            return 1 if args.mission == "vehicle" else 2
        except Exception as exc:  # MissionTimeout / MissionRejected from the transfer
            _err(f"mission download failed: {exc}")
            return 1
        plan = setup.plan
        _err(
            f"mission from {plan.source}: {len(plan.waypoints)} waypoints, "
            f"{len(plan.zones)} no-fly zones (origin: {setup.decoder.assembler.origin_source}) "
            f"{since()}"
        )
        planner = prebuilt or build_plan_source(plan, settings, options)

        def resync(r: Runner) -> list:
            return resync_after_reboot(
                r, vehicle_mission=args.mission == "vehicle", scenario=scenario,
                rebuild=lambda p: build_plan_source(p, settings, options),
                say=lambda text: _err(f"{text} {since()}"),
            )  # fmt: skip

        runner = Runner(setup, planner, planner_log=planner_log, resync=resync)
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
            "decode": {
                "accepted": dict(runner.decoder.accepted),
                "no_value": dict(runner.decoder.counters),
            },
            **runner.input_counters(),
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
