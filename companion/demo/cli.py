"""``swerve demo [SCENARIO] [--out DIR] [--speedup N] [--lockstep] [--no-vo] [--list]
[--signing-key FILE] [--no-signing] [--allow-unsigned LIST] [--autopilot ardupilot|px4]
[--param NAME=VALUE]... [--mode MODE]``.

``--autopilot px4`` flies the SITL's PX4 personality (``swerve sitl --autopilot px4``) with
``swerve fly --autopilot px4`` (OFFBOARD setpoints); the default is ArduPlane. ``--param``
sets a SITL parameter at start-up, by the autopilot's name (``swerve sitl --param``), e.g.
``--param COM_OBL_RC_ACT=5`` for PX4's Hold on offboard loss. ``--mode`` is the SITL's start
mode (``swerve sitl --mode``, default AUTO): ``--mode LOITER`` (PX4: HOLD) keeps the aircraft
circling its start until the companion takes over, so that a slow start-up (a lossy link) does
not leave it flying the mission unguided meanwhile.

Flies a scenario end to end — ``swerve sitl`` and ``swerve fly`` as separate processes on
free loopback ports (see :mod:`companion.demo.run`) — then scores the SITL's truth log
(:mod:`mission.scoring`) into ``DIR/summary.json`` and draws ``DIR/report.png``. Besides the
scoring keys, summary.json has ``ended_by``, ``vo`` and the companion's input counters
(``traffic_rejected``, ``link_dropped``, ``decode_rejected``: :data:`companion.demo.run.
INPUT_COUNTER_KEYS`).

The link between the two is signed (MAVLink 2): with ``--signing-key FILE`` by that key,
otherwise by a fresh random key written to ``DIR/signing.key`` (mode 0600) for this flight;
``--no-signing`` flies the link unsigned. ``--allow-unsigned`` goes to both processes.
``--lockstep`` flies both processes in lockstep (:mod:`fdm.sim`): the truth log is the same
byte for byte in every run, at any machine load; ``--speedup`` is then a cap.

A scenario with a ``faults:`` section is flown with its faults (the SITL applies the
vehicle's, the orchestrator kills and restarts the companion) and ``summary.json`` gains
``faults``: the fault events in time order (``t_s``, ``fault``, ``phase`` and the fault's
fields).

Exit codes: 0 the mission completed with no loss of separation and no no-fly-zone
incursion; 1 the flight failed (or was interrupted); 2 bad usage or input (e.g. a scenario
with an error, named with its field).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from importlib import resources
from pathlib import Path

HELP = "fly a scenario end to end (SITL + companion on loopback), write summary.json and report.png"

DEFAULT_SCENARIO = "demo"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help=f"built-in scenario name or scenario file (default: {DEFAULT_SCENARIO})",
    )
    parser.add_argument("--out", default="demo-out", help="output directory (default: demo-out)")
    parser.add_argument(
        "--speedup", type=float, default=8.0, help="sim time per wall time (default: 8)"
    )
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="repeatable flight: vehicle time advances only as the companion acknowledges it "
        "(the same truth log at any load; --speedup becomes a cap)",
    )
    parser.add_argument(
        "--no-vo", action="store_true", help="fly without the Velocity-Obstacle constraint"
    )
    parser.add_argument("--list", action="store_true", help="list the built-in scenarios and exit")
    parser.add_argument(
        "--quiet", action="store_true", help="no progress lines, only the final result"
    )
    parser.add_argument(
        "--signing-key",
        default=None,
        metavar="FILE",
        help="sign the link with this key file (default: a temporary key in DIR/signing.key)",
    )
    parser.add_argument("--no-signing", action="store_true", help="fly the link unsigned")
    parser.add_argument(
        "--allow-unsigned",
        default=None,
        metavar="LIST",
        help="message names/ids both processes accept unsigned (default RADIO_STATUS,RADIO)",
    )
    parser.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),
        default="ardupilot",
        help="the SITL's autopilot personality and the companion's rules: ArduPlane "
        "(default, GUIDED) or PX4 (OFFBOARD)",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a SITL parameter at start-up, the autopilot's name (repeatable; swerve sitl "
        "--param), e.g. COM_OF_LOSS_T=2",
    )
    parser.add_argument(
        "--mode",
        default=None,
        help="the SITL's start mode (swerve sitl --mode; default AUTO), e.g. LOITER to circle "
        "the start until the companion takes over",
    )


def _count(n: int, what: str) -> str:
    return f"{n} {what}" if n == 1 else f"{n} {what}s"


def _one_line(description: str) -> str:
    """The first sentence of a scenario's description, on one line."""
    text = " ".join(description.split())
    end = text.find(". ")
    return text if end < 0 else text[: end + 1]


def _list_builtins() -> int:
    from mission.scenario import builtin_names, load_builtin

    for name in builtin_names():
        scenario = load_builtin(name)
        facts = (
            f"{_count(len(scenario.mission) - 1, 'leg')}, "
            f"{_count(len(scenario.traffic), 'intruder')}, "
            f"{_count(len(scenario.no_fly_zones), 'zone')}, {scenario.duration_s:g} s"
        )
        print(f"{name:<16} {_one_line(scenario.description) or '(no description)'} [{facts}]")
    return 0


def _ms(value: float | None) -> str:
    """A latency for people: 0.1 ms resolution."""
    return "n/a" if value is None else f"{value:.1f}"


def _resolve(ref: str):
    """(scenario, file path for the companion) for a built-in name or a file."""
    from mission.scenario import builtin_names, load_builtin, load_scenario

    path = Path(ref)
    if path.suffix in (".yaml", ".yml", ".json") or path.exists():
        return load_scenario(path), path.resolve()
    if ref in builtin_names():
        res = resources.files("mission") / "scenarios" / f"{ref}.yaml"
        return load_builtin(ref), Path(str(res))
    return load_scenario(path), path.resolve()  # raises a ScenarioError naming the file


def _signing_key_file(args: argparse.Namespace, out_dir: Path) -> Path | None:
    """The key file both processes get: ``--signing-key`` (checked here, so a bad one exits
    2 before anything starts), a fresh one in ``out_dir/signing.key``, or None
    (``--no-signing``)."""
    from mission.signing import load_key, new_key, parse_allow_unsigned, write_key_file

    parse_allow_unsigned(args.allow_unsigned)
    if args.no_signing:
        if args.signing_key is not None:
            raise ValueError("--no-signing and --signing-key exclude each other")
        return None
    if args.signing_key is not None:
        load_key(args.signing_key)
        return Path(args.signing_key).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    return write_key_file(out_dir / "signing.key", new_key()).resolve()


def fault_events(log, faults_log: Path) -> list[dict]:
    """The faults that happened, in time order: the SITL's (truth-log ``fault`` events) and
    the orchestrator's (``faults.jsonl``: the companion kill and restart)."""
    events = [dict(e) for e in log.events if e.get("what") == "fault"]
    if faults_log.exists():
        for line in faults_log.read_text(encoding="utf-8").splitlines():
            if line.strip():
                events.append(json.loads(line))
    for e in events:
        e.pop("what", None)
        e.pop("type", None)
    return sorted(events, key=lambda e: e.get("t_s") or 0.0)


def run(args: argparse.Namespace) -> int:
    if args.list:
        return _list_builtins()
    if args.speedup <= 0:
        print("swerve demo: --speedup must be > 0", file=sys.stderr)
        return 2
    for pair in args.param:
        name, sep, value = pair.partition("=")
        try:
            float(value)
        except ValueError:
            sep = ""
        if not (sep and name.strip()):
            print(f"swerve demo: --param {pair!r}: expected NAME=VALUE (a number)", file=sys.stderr)
            return 2
    from mission.scenario import ScenarioError

    try:
        scenario, scenario_file = _resolve(args.scenario)
    except ScenarioError as exc:
        print(f"swerve demo: {exc}", file=sys.stderr)
        return 2

    from companion.demo.report import write_report
    from companion.demo.run import DemoPaths, fly_scenario, input_counters
    from companion.logs import read_planner_log
    from mission.scoring import score
    from mission.truth import TruthLogError, read_truth_log

    paths = DemoPaths(Path(args.out))
    try:
        key_file = _signing_key_file(args, paths.out_dir)
    except ValueError as exc:  # SigningKeyError names the file and the reason
        print(f"swerve demo: {exc}", file=sys.stderr)
        return 2
    say = (lambda line: None) if args.quiet else (lambda line: print(line, file=sys.stderr))
    say(
        f"swerve demo: flying {scenario.name!r} at {args.speedup:g}x"
        f"{' (cap, lockstep)' if args.lockstep else ''} "
        f"({'no VO' if args.no_vo else 'with VO'}), output in {paths.out_dir}/"
    )
    outcome = fly_scenario(
        args.scenario,
        scenario_file,
        paths,
        speedup=args.speedup,
        duration_s=scenario.duration_s,
        use_vo=not args.no_vo,
        progress=say,
        signing_key=key_file,
        allow_unsigned=args.allow_unsigned,
        lockstep=args.lockstep,
        companion_kill=scenario.faults.companion_kill if scenario.faults is not None else None,
        autopilot=args.autopilot,
        sitl_params=tuple(args.param),
        sitl_mode=args.mode,
    )
    # the flight is over: a further Ctrl-C must not cut the summary and report short
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        log = read_truth_log(paths.truth)
    except (OSError, TruthLogError) as exc:
        print(
            f"swerve demo: no usable truth log ({exc}); see {paths.sitl_log} and {paths.fly_log}",
            file=sys.stderr,
        )
        return 1
    records = read_planner_log(paths.planner_log)
    restarted = paths.restart_dir / "planner.jsonl"
    if restarted.exists():  # the companion was killed and restarted (faults.companion_kill)
        records = records + read_planner_log(restarted)
    summary = score(log, planner_records=records, wall_seconds=outcome.wall_seconds)
    summary["ended_by"] = outcome.ended_by
    if scenario.faults is not None:
        summary["faults"] = fault_events(log, paths.faults_log)
    summary["vo"] = not args.no_vo
    if args.autopilot != "ardupilot":
        summary["autopilot"] = args.autopilot
    summary.update(input_counters(records))
    paths.summary.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    write_report(paths.report, log, records, summary)
    ok = (
        bool(summary["mission_complete"])
        and summary["losses_of_separation"] == 0
        and summary["nfz_incursions"] == 0
        and outcome.ended_by != "interrupted"
    )
    min_sep = summary.get("min_separation_m")
    print(
        f"swerve demo: {'PASS' if ok else 'FAIL'} {scenario.name}: waypoints "
        f"{summary['waypoints_reached']}/{summary['waypoints_total']}, min separation "
        f"{'n/a' if min_sep is None else f'{min_sep:.1f} m'} "
        f"(R_safe {summary['safe_radius_m']:g}), "
        f"LoS {summary['losses_of_separation']}, NFZ {summary['nfz_incursions']}, "
        f"replan p50/p99 {_ms(summary['replan_ms_p50'])}/{_ms(summary['replan_ms_p99'])} ms, "
        f"{summary['sim_seconds']:.0f} s sim in {summary['wall_seconds']:.1f} s wall "
        f"({outcome.ended_by}); wrote {paths.summary} and {paths.report}"
    )
    return 0 if ok else 1
