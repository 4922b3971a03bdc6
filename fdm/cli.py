"""``swerve sitl``: fly a scenario in the SITL harness and serve MAVLink on loopback.

``swerve sitl [SCENARIO] [--autopilot ardupilot|px4] [--aircraft NAME] [--aircraft-path DIR]
[--mavlink URL]... [--speedup N] [--truth FILE] [--duration S] [--mode MODE]
[--param NAME=VALUE]... [--signing-key FILE] [--allow-unsigned LIST]
[--lockstep [--lockstep-timeout S]]``

``--autopilot`` picks the autopilot the vehicle is on MAVLink (:mod:`fdm.personality`), over
the same JSBSim aircraft and control loops: ``ardupilot`` (default) an ArduPlane-like
autopilot (:mod:`fdm.autopilot`), ``px4`` a PX4 fixed-wing (:mod:`fdm.px4`: MAV_AUTOPILOT_PX4
heartbeat with PX4's main/sub custom modes, MISSION / HOLD / RTL / OFFBOARD, missions without
a home item at seq 0, PX4 parameter names such as COM_OF_LOSS_T, COM_OBL_RC_ACT and
NAV_LOITER_RAD, offboard fixed-wing setpoints and the offboard-loss failsafe). ``--mode`` and
``--param`` take the chosen autopilot's names: ArduPlane's AUTO, LOITER, RTL, GUIDED, ... or
PX4's MISSION, HOLD, RTL (``AUTO`` means MISSION and ``LOITER`` HOLD for px4, so a scenario
that starts in AUTO starts a PX4 in MISSION; OFFBOARD cannot be a start mode: PX4 enters it
only once a setpoint stream runs).

SCENARIO is a built-in scenario name (``swerve sitl --list``) or a scenario file; default
``demo``. Endpoints default to ``tcpin:127.0.0.1:5760`` and ``udpout:127.0.0.1:14550`` (as
ArduPilot SITL + MAVProxy give); any ``--mavlink`` replaces both. ``--speedup N`` runs sim time
N x wall time; ``--speedup 0`` runs as fast as the machine allows. ``--duration`` is sim
seconds (default: until SIGINT/SIGTERM). ``--lockstep``: vehicle time advances only when the
companion has acknowledged the previous tick (see :mod:`fdm.sim`), so a flight's truth log is
the same at any load and speedup; ``--speedup`` is then a cap. With no acknowledgement for
``--lockstep-timeout`` wall seconds (default 60) the SITL warns and exits 1. Once the endpoints
are open one line goes to
stdout::

    swerve sitl: ready scenario=demo mavlink=tcpin:127.0.0.1:5760,udpout:127.0.0.1:14550 \
        speedup=1 sysid=1 autopilot=ardupilot

(with the real port numbers when port 0 was asked for). ``--signing-key FILE`` (64 hex digits
or a passphrase, :mod:`mission.signing`) signs every frame sent and drops unsigned commands, as
ArduPilot does once keyed (a key can also be set at run time by SETUP_SIGNING while disarmed).
``--allow-unsigned LIST`` (comma-separated) names what passes unsigned: message names or ids
(default RADIO_STATUS,RADIO; a list replaces the default, ``none`` allows nothing) and
endpoint URLs as given to ``--mavlink`` (that endpoint is ArduPilot's USB channel: anything
passes on it — e.g. for a MAVSDK ground station, which cannot sign). SIGINT/SIGTERM stop the
run cleanly: the truth log is complete up to the last sample. Exit codes: 0 done, 1 failed
(e.g. a port is taken, the model does not trim), 2 bad usage or input (a scenario error names
the file and the field; a bad key file names the file and the reason).
"""

from __future__ import annotations

import argparse
import sys

HELP = "fly a scenario in the JSBSim SITL with an ArduPlane- or PX4-like autopilot on MAVLink"

DEFAULT_ENDPOINTS = ("tcpin:127.0.0.1:5760", "udpout:127.0.0.1:14550")
DEFAULT_SCENARIO = "demo"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario", nargs="?", default=DEFAULT_SCENARIO, help="built-in name or scenario file"
    )
    parser.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),
        default="ardupilot",
        help="the autopilot the SITL is on MAVLink: ardupilot (ArduPlane-like, default) or px4 "
        "(PX4 fixed-wing: its heartbeat, modes, mission convention, parameters, offboard)",
    )
    parser.add_argument("--aircraft", default=None, help="JSBSim model (default: scenario's)")
    parser.add_argument("--aircraft-path", default=None, help="directory of extra JSBSim models")
    parser.add_argument(
        "--mavlink",
        action="append",
        default=None,
        metavar="URL",
        help="endpoint tcpin:|tcp:|udpin:|udpout:HOST:PORT (repeatable; replaces the defaults)",
    )
    parser.add_argument(
        "--speedup", type=float, default=1.0, help="sim time / wall time (0: as fast as possible)"
    )
    parser.add_argument("--truth", default=None, metavar="FILE", help="write the truth log here")
    parser.add_argument("--duration", type=float, default=None, help="stop after S sim seconds")
    parser.add_argument(
        "--mode",
        default="AUTO",
        help="start mode, the autopilot's name (default AUTO; for px4 AUTO is MISSION, "
        "also HOLD, RTL)",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a parameter at start-up, the autopilot's name (repeatable; px4 e.g. "
        "COM_OF_LOSS_T=2, COM_OBL_RC_ACT=5)",
    )
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="advance vehicle time only when the companion acknowledges each tick "
        "(SYSTEM_TIME, time_unix_usec 0); --speedup becomes a cap",
    )
    parser.add_argument(
        "--lockstep-timeout",
        type=float,
        default=60.0,
        metavar="S",
        help="with --lockstep: stop (exit 1) after S wall seconds without an ack (default 60)",
    )
    parser.add_argument("--list", action="store_true", help="list built-in scenarios and exit")
    parser.add_argument(
        "--signing-key",
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key file (64 hex digits or a passphrase): sign telemetry, "
        "drop unsigned commands",
    )
    parser.add_argument(
        "--allow-unsigned",
        default=None,
        metavar="LIST",
        help="with --signing-key: message names/ids and/or --mavlink endpoint URLs that pass "
        "unsigned (default RADIO_STATUS,RADIO; 'none': nothing)",
    )


def _load(name: str):
    from pathlib import Path

    from mission.scenario import builtin_names, load_builtin, load_scenario

    if Path(name).is_file():
        return load_scenario(name)
    if name in builtin_names():
        return load_builtin(name)
    if name.endswith((".yaml", ".yml", ".json")) or "/" in name:
        return load_scenario(name)  # raises ScenarioError "cannot read"
    return load_builtin(name)  # raises ScenarioError listing the built-ins


def endpoint_urls(mavlink: list[str] | None) -> list[str]:
    """The endpoints to open: the ``--mavlink`` URLs when any were given, else the defaults."""
    return list(mavlink) if mavlink else list(DEFAULT_ENDPOINTS)


def _parse_params(pairs: list[str]) -> dict[str, float]:
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep:
            raise ValueError(f"--param {pair!r}: expected NAME=VALUE")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--param {pair!r}: value {value!r} is not a number") from None
    return out


def split_allow_unsigned(text: str | None) -> tuple[str | None, list[str]]:
    """``--allow-unsigned`` -> (the message part for :func:`mission.signing.parse_allow_unsigned`,
    the endpoint URLs): an item with a ':' is an endpoint. With only endpoints given, the
    messages keep their default."""
    if text is None:
        return None, []
    items = [item.strip() for item in text.split(",")]
    urls = [item for item in items if ":" in item]
    messages = [item for item in items if item and ":" not in item]
    if urls and not messages:
        return None, urls
    return ",".join(messages), urls


def run(args: argparse.Namespace) -> int:  # noqa: C901 - linear start-up sequence
    import math
    import signal
    import time

    from fdm.endpoint import EndpointSet, parse_endpoint_url
    from fdm.personality import personality
    from mission.scenario import ScenarioError, builtin_names
    from mission.signing import Signing, load_key, parse_allow_unsigned

    if args.list:
        print("\n".join(builtin_names()))
        return 0
    try:
        scenario = _load(args.scenario)
    except ScenarioError as exc:
        print(f"swerve sitl: bad scenario: {exc}", file=sys.stderr)
        return 2
    urls = endpoint_urls(args.mavlink)
    try:
        for url in urls:
            parse_endpoint_url(url)
        params = _parse_params(args.param)
        if math.isnan(args.speedup) or args.speedup < 0:
            raise ValueError(f"--speedup must be >= 0, got {args.speedup}")
        if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
            raise ValueError(f"--duration must be a positive number, got {args.duration}")
        if not (math.isfinite(args.lockstep_timeout) and args.lockstep_timeout > 0):
            raise ValueError(f"--lockstep-timeout must be > 0, got {args.lockstep_timeout}")
        mode = personality(args.autopilot).start_mode(args.mode)
        key = load_key(args.signing_key) if args.signing_key else None
        allow_messages, open_urls = split_allow_unsigned(args.allow_unsigned)
        allow = parse_allow_unsigned(allow_messages)
        for url in open_urls:
            parse_endpoint_url(url)
    except ValueError as exc:  # SigningKeyError included: it names the file and the reason
        print(f"swerve sitl: {exc}", file=sys.stderr)
        return 2

    from fdm.aircraft import AircraftError, AircraftModelError, TrimError
    from fdm.sim import Sitl
    from mission.truth import TruthLogWriter, header_from_scenario

    stop = {"flag": False}

    def _on_signal(signum, frame) -> None:
        stop["flag"] = True

    previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    endpoints = truth = None
    sitl = None
    try:
        try:
            endpoints = EndpointSet.open(urls)
        except OSError as exc:
            print(f"swerve sitl: cannot open endpoint: {exc}", file=sys.stderr)
            return 1
        try:
            signing = Signing(key, clock=time.time, allow_unsigned=allow)
            endpoints.use_signing(signing, open_urls)
        except ValueError as exc:
            print(f"swerve sitl: {exc}", file=sys.stderr)
            return 2
        if args.truth:
            try:
                truth = TruthLogWriter(args.truth, header_from_scenario(scenario, 10.0))
            except OSError as exc:
                print(f"swerve sitl: --truth {args.truth}: {exc.strerror or exc}", file=sys.stderr)
                return 2
        try:
            sitl = Sitl(
                scenario,
                endpoints=endpoints,
                truth=truth,
                model=args.aircraft,
                aircraft_path=args.aircraft_path,
                start_mode=mode,
                param_overrides=params,
                autopilot=args.autopilot,
                lockstep=args.lockstep,
                lockstep_timeout_s=args.lockstep_timeout,
                on_warning=lambda text: print(f"swerve sitl: {text}", file=sys.stderr, flush=True),
            )
        except AircraftModelError as exc:
            print(f"swerve sitl: {exc}", file=sys.stderr)
            return 2
        except (TrimError, ValueError) as exc:
            print(f"swerve sitl: {exc}", file=sys.stderr)
            return 2 if isinstance(exc, ValueError) and not isinstance(exc, TrimError) else 1
        speed = "max" if args.speedup == 0 or math.isinf(args.speedup) else f"{args.speedup:g}"
        print(
            f"swerve sitl: ready scenario={scenario.name} mavlink={','.join(endpoints.urls)} "
            f"speedup={speed} sysid={sitl.system_id} autopilot={args.autopilot}"
            + (" lockstep" if args.lockstep else ""),
            flush=True,
        )
        try:
            sitl.run(
                duration_s=args.duration,
                speedup=args.speedup,
                should_stop=lambda: stop["flag"],
            )
        except AircraftError as exc:  # JSBSim stopped integrating: nothing left to fly
            print(f"swerve sitl: flight dynamics failed: {exc}", file=sys.stderr)
            return 1
        stats = endpoints.stats()
        print(
            f"swerve sitl: stopped at t={sitl.state.t_s:.1f}s mode={sitl.autopilot.mode_name} "
            f"rx={stats.messages} dropped={stats.dropped} garbage_bytes={stats.garbage_bytes}",
            file=sys.stderr,
        )
        if signing.enabled or signing.counters:
            counts = " ".join(f"{k}={v}" for k, v in sorted(signing.counters.items()))
            print(f"swerve sitl: signing {counts or 'idle'}", file=sys.stderr)
        return 1 if sitl.lockstep_timed_out else 0
    finally:
        if sitl is not None:
            sitl.close()
        else:
            if truth is not None:
                truth.close()
            if endpoints is not None:
                endpoints.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
