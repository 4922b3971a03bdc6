"""The ``swerve`` command line: one entry point, one sub-command per capability.

Each sub-command lives in its own module, which exposes ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int`` (the process exit code). Modules keep
their heavy imports inside ``run`` so ``swerve --help`` stays fast. This table is the one
place that names both ``companion`` and ``fdm`` modules: ``companion``'s runtime code never
imports ``fdm``; the CLI only dispatches to it, as a shell would.

Exit codes: 0 success, 1 the operation failed (e.g. a flight failed), 2 bad usage or input.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from companion import __version__

#: (sub-command, module). A module that does not exist yet is simply not offered.
COMMANDS: tuple[tuple[str, str], ...] = (
    ("sitl", "fdm.cli"),
    ("fly", "companion.fly.cli"),
    ("mission", "mission.cli"),
    ("signing", "mission.signing_cli"),
    ("demo", "companion.demo.cli"),
    ("bench", "companion.bench.cli"),
    ("campaign", "companion.campaign.cli"),
)


def _available() -> list[tuple[str, object]]:
    found = []
    for name, module_name in COMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and module_name.startswith(exc.name):
                continue  # that sub-command is not built yet
            raise
        found.append((name, module))
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swerve",
        description="Swerve: online NURBS replanning companion for fixed-wing UAVs over MAVLink.",
    )
    parser.add_argument("--version", action="version", version=f"swerve {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in _available():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args._run(args))
    except KeyboardInterrupt:
        print("swerve: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
