"""The ``swerve`` entry point: its sub-commands and the console script."""

import re
import subprocess
import sys

import pytest

from companion.cli import main

# written out, not read from companion.cli.COMMANDS: the CLI offers only the sub-commands whose
# module imports, so a broken module must fail this list, not shrink it
SUBCOMMANDS = ("sitl", "fly", "mission", "signing", "demo", "bench", "campaign")
BENCHMARKS = ("nurbs", "optimizer", "planner", "sitl", "soak", "campaign")


def _listed(help_text: str) -> list[str]:
    """Sub-command names of an argparse help: the indented lines under the COMMAND heading."""
    section = help_text.split("COMMAND\n", 2)[-1].split("\noptions:", 1)[0]
    return re.findall(r"^    (\S+)\s", section, flags=re.MULTILINE)


def test_no_arguments_prints_help_listing_every_subcommand(capsys):
    assert main([]) == 2
    out = capsys.readouterr().out
    assert out.startswith("usage: swerve")
    assert _listed(out) == list(SUBCOMMANDS)


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_every_subcommand_has_its_own_help(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: swerve {name} ")


def test_bench_offers_every_benchmark(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    out = capsys.readouterr().out
    assert "{" + ",".join(sorted(BENCHMARKS)) + "}" in out


def test_console_script_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "companion", "--version"], capture_output=True, text=True
    )
    assert proc.returncode == 0
    assert proc.stdout.startswith("swerve ")
