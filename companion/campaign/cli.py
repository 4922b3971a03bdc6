"""``swerve campaign run|report``: encounter campaigns (see :mod:`companion.campaign.runner`).

``run [--model FILE] --count N --seed S --arms A,B --sim kinematic|sitl --workers W
--backend local|ray [--address ADDR] --out DIR [--resume] [--scenarios PATH...] [--class C,...]
[--worker-memory GB]`` draws N
encounters from the model (default: the shipped ``mission/encounter_models/default.yaml``),
or takes the given scenario files, flies each with each arm and appends one row per
(encounter, arm) to ``DIR/rows.jsonl``; ``report DIR [--against OTHER]`` writes
``DIR/report.md``, ``DIR/report.png`` and ``DIR/metrics.json`` (with ``--against``, how the
outcomes agree encounter by encounter with campaign OTHER on the same encounters, e.g. the
SITL vs the kinematic loop).

Exit codes: 0 done; 1 interrupted by SIGINT (Ctrl-C) or SIGTERM (the rows written so far are
valid; ``--resume`` goes on);
2 bad usage or input (a model or scenario file with an error, named with its field).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

HELP = "encounter campaigns: fly drawn encounters with several arms, report rates with CIs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="campaign_command", metavar="{run,report}")
    run = sub.add_parser("run", help="draw encounters and fly them with each arm")
    run.add_argument("--model", type=Path, help="encounter model file (default: the shipped one)")
    run.add_argument("--count", type=int, help="encounters to draw (required without --scenarios)")
    run.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    run.add_argument(
        "--arms",
        default="swerve,no-vo,unmitigated,ap-avoidance",
        help="comma-separated arms (default: all four)",
    )
    run.add_argument("--sim", choices=("kinematic", "sitl"), default="kinematic")
    run.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="processes (kinematic) or flights at once (sitl); default: CPUs",
    )
    run.add_argument(
        "--worker-memory",
        type=float,
        metavar="GB",
        help="address-space cap per local worker process, GiB; a run that needs more gets an "
        "error row (default: 80%% of physical memory / workers)",
    )
    run.add_argument("--backend", choices=("local", "ray"), default="local")
    run.add_argument("--address", help="an existing Ray cluster (with --backend ray)")
    run.add_argument("--out", type=Path, required=True, help="campaign directory")
    run.add_argument("--resume", action="store_true", help="skip the pairs already done")
    run.add_argument(
        "--scenarios",
        type=Path,
        nargs="+",
        help="scenario files or directories to fly instead of drawing",
    )
    run.add_argument(
        "--class",
        dest="classes",
        help="comma-separated classes of the drawn encounters to fly (standard, dense, clear; "
        "default: all); the others are skipped, their indices kept",
    )
    run.add_argument("--speedup", type=float, default=8.0, help="SITL speedup (default 8)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    rep = sub.add_parser("report", help="write report.md / report.png from a campaign's rows")
    rep.add_argument("dir", type=Path)
    rep.add_argument("--nmac-radius", type=float, default=15.0, help="m (default 15)")
    rep.add_argument("--well-clear", type=float, default=100.0, help="m (default 100)")
    rep.add_argument(
        "--deviation",
        type=float,
        default=50.0,
        help="nuisance: deviation from the nominal path beyond the baseline's own, m (default 50)",
    )
    rep.add_argument("--boot", type=int, default=2000, help="bootstrap resamples (default 2000)")
    rep.add_argument("--boot-seed", type=int, default=0)
    rep.add_argument(
        "--against",
        type=Path,
        metavar="OTHER",
        help="another campaign dir on the same encounters (e.g. kinematic beside sitl): "
        "report how often the two agree",
    )


def _err(msg: str) -> int:
    print(f"swerve campaign: {msg}", file=sys.stderr)
    return 2


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM ends a campaign as Ctrl-C does: whole rows, exit 1


def _run(args: argparse.Namespace) -> int:
    import signal

    before = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return _run_campaign(args)
    finally:
        signal.signal(signal.SIGTERM, before)


def _run_campaign(args: argparse.Namespace) -> int:
    from companion.campaign.arms import supported_arms
    from companion.campaign.runner import CampaignError, CampaignSpec, parse_arms, run_campaign
    from mission.encounter_model import EncounterModelError, default_model_path, load_model

    if args.scenarios and (args.count is not None or args.model is not None):
        return _err("--scenarios runs the given files: it takes no --count or --model")
    if not args.scenarios and (args.count is None or args.count < 1):
        return _err("--count N (>= 1) is required without --scenarios")
    if args.seed < 0:
        return _err("--seed must be >= 0")
    classes: tuple[str, ...] = ()
    if args.classes is not None:
        from mission.encounters import CLASSES

        classes = tuple(c.strip() for c in args.classes.split(",") if c.strip())
        bad = [c for c in classes if c not in CLASSES]
        if bad or not classes:
            return _err(f"--class: {', '.join(bad) or 'none given'}; classes: {', '.join(CLASSES)}")
        if args.scenarios:
            return _err("--class picks drawn encounters: it takes no --scenarios")
    if args.workers < 1:
        return _err("--workers must be >= 1")
    if args.address and args.backend != "ray":
        return _err("--address is for --backend ray")
    if args.sim == "sitl" and args.backend == "ray":
        return _err("--sim sitl runs on the local machine only (--backend local)")
    if args.speedup <= 0:
        return _err("--speedup must be > 0")
    if args.worker_memory is not None and args.worker_memory <= 0:
        return _err("--worker-memory must be > 0 (GiB)")
    try:
        model = None
        if not args.scenarios:
            model = (args.model or default_model_path()).resolve()
            load_model(model)  # validate now: a bad model is bad input
        arms = parse_arms(args.arms, supported_arms(args.sim))
        spec = CampaignSpec(
            out_dir=args.out,
            arms=arms,
            sim=args.sim,
            model_path=model,
            count=args.count or 0,
            seed=args.seed,
            scenarios=tuple(p.resolve() for p in (args.scenarios or ())),
            classes=classes,
        )
        ok, written = run_campaign(
            spec,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            resume=args.resume,
            quiet=args.quiet,
            speedup=args.speedup,
            memory_limit=None if args.worker_memory is None else int(args.worker_memory * 2**30),
        )
    except (CampaignError, EncounterModelError) as exc:
        return _err(str(exc))
    if not ok:
        print(
            f"swerve campaign: interrupted after {written} rows; the rows in "
            f"{args.out}/rows.jsonl are valid, --resume goes on",
            file=sys.stderr,
        )
        return 1
    print(
        f"swerve campaign: wrote {written} rows to {args.out}/rows.jsonl; "
        f"report: swerve campaign report {args.out}",
        file=sys.stderr,
    )
    return 0


def _report(args: argparse.Namespace) -> int:
    from companion.campaign.metrics import MetricsConfig
    from companion.campaign.report import write_report

    cfg = MetricsConfig(
        nmac_radius_m=args.nmac_radius,
        well_clear_m=args.well_clear,
        deviation_m=args.deviation,
        n_boot=args.boot,
        seed=args.boot_seed,
    )
    try:
        write_report(args.dir, cfg, against=args.against)
    except (FileNotFoundError, ValueError) as exc:
        return _err(str(exc))
    print(f"swerve campaign: wrote {args.dir}/report.md and {args.dir}/report.png", file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    if args.campaign_command == "run":
        return _run(args)
    if args.campaign_command == "report":
        return _report(args)
    return _err("give a sub-command: run or report")
