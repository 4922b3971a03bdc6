"""``swerve bench nurbs|optimizer|planner|sitl|soak|campaign [--json] [--quick]
[--duration-s S] [--scenarios FILE... | --model FILE]``.

Each benchmark module exposes ``run(quick: bool) -> dict`` returning one JSON-able object
(figures plus the anchor measured in the same run) and ``describe(result) -> str`` for people.
``--quick`` shrinks the workload so tests can check the plumbing; figures quoted anywhere come
from full runs. ``--duration-s`` is the soak's vehicle time (:mod:`companion.bench.soak`).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

HELP = "run a benchmark beside its anchor (geomdl, scipy, bare JSBSim) in the same run"

BENCHES: dict[str, str] = {
    "nurbs": "companion.bench.nurbs",
    "optimizer": "companion.bench.optimizer",
    "planner": "companion.bench.planner",
    "sitl": "fdm.bench",
    "soak": "companion.bench.soak",
    "campaign": "companion.bench.campaign",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("which", choices=sorted(BENCHES), help="which benchmark")
    parser.add_argument("--json", action="store_true", help="print one JSON object only")
    parser.add_argument("--quick", action="store_true", help="tiny workload (plumbing check)")
    parser.add_argument(
        "--duration-s",
        type=float,
        default=None,
        metavar="S",
        help="soak only: vehicle seconds to fly (default 3600; 120 with --quick)",
    )
    parser.add_argument(
        "--scenarios",
        nargs="+",
        metavar="FILE",
        help="campaign only: fly these scenario files instead of the two samples",
    )
    parser.add_argument(
        "--model",
        metavar="FILE",
        default=None,
        help="campaign only: draw the model sample from this encounter model file"
        " (default: the shipped default model)",
    )


def run(args: argparse.Namespace) -> int:
    try:
        module = importlib.import_module(BENCHES[args.which])
    except ModuleNotFoundError as exc:
        print(f"swerve bench: '{args.which}' is not available yet ({exc})", file=sys.stderr)
        return 2
    if not args.json:
        print(f"swerve bench {args.which}: running ...", file=sys.stderr)
    extra = {}
    if args.duration_s is not None:
        if args.which != "soak":
            print("swerve bench: --duration-s is for the soak only", file=sys.stderr)
            return 2
        if not args.duration_s > 0:
            print(f"swerve bench: --duration-s must be > 0, got {args.duration_s}", file=sys.stderr)
            return 2
        extra["duration_s"] = args.duration_s
    scenario_files = getattr(args, "scenarios", None)
    if scenario_files and args.which != "campaign":
        print("swerve bench: --scenarios is for 'campaign' only", file=sys.stderr)
        return 2
    model_file = getattr(args, "model", None)
    if model_file and args.which != "campaign":
        print("swerve bench: --model is for 'campaign' only", file=sys.stderr)
        return 2
    if model_file and scenario_files:
        print("swerve bench: --model and --scenarios exclude each other", file=sys.stderr)
        return 2
    if model_file:
        from mission.encounter_model import EncounterModelError, load_model

        try:
            load_model(model_file)
        except EncounterModelError as exc:
            print(f"swerve bench: {exc}", file=sys.stderr)
            return 2
        extra["model"] = model_file
    if scenario_files:
        from mission.scenario import load_scenario
        from mission.scenario_types import ScenarioError

        try:
            extra["scenarios"] = [load_scenario(f) for f in scenario_files]
        except (ScenarioError, OSError) as exc:
            print(f"swerve bench: {exc}", file=sys.stderr)
            return 2
    if args.which == "campaign":  # BLAS on one thread, as in a campaign's workers
        from companion.process import configure_planner_process

        configure_planner_process()
    result = module.run(quick=args.quick, **extra)
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        print(module.describe(result))
    return 0
