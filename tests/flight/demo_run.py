"""Run ``swerve demo`` as a subprocess to the end, for the flight tests.

One helper for every flight test that flies a whole demo: it starts ``python -m companion demo
TARGET --out OUT --speedup N --quiet [extra args]`` in its own session, waits at most
``wall_limit_s``, and on a timeout stops it with SIGINT (the demo ends its own ``sitl`` and
``fly`` children and writes what it has), then SIGKILL by PID if it still runs. Returns a
:class:`DemoResult`: exit code, output, the parsed ``summary.json`` (None when none was
written), the out directory, and ``context`` — the output's tail and the tails of the demo's
process logs, for assertion messages.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = ["DemoResult", "run_demo"]

_LOGS = ("fly.log", "fly-restart.log", "sitl.log")


@dataclass(frozen=True)
class DemoResult:
    rc: int
    output: str
    summary: dict | None
    out: Path
    context: str


def run_demo(
    target: str | Path,
    out: Path,
    *,
    speedup: float,
    wall_limit_s: float,
    extra_args: tuple[str, ...] = (),
) -> DemoResult:
    """Fly ``target`` (a built-in scenario name or a scenario file) with ``swerve demo``."""
    cmd = [sys.executable, "-m", "companion", "demo", str(target), "--out", str(out)]
    cmd += ["--speedup", f"{speedup:g}", "--quiet", *extra_args]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    try:
        output, _ = proc.communicate(timeout=wall_limit_s)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGINT)  # the demo stops its own children on SIGINT
        try:
            output, _ = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            output, _ = proc.communicate()
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
    context = f"{target}: rc={proc.returncode}\n{output[-3000:]}"
    for log in _LOGS:
        if (out / log).exists():
            context += f"\n--- {log}:\n" + (out / log).read_text(errors="replace")[-1500:]
    return DemoResult(proc.returncode, output, summary, out, context)
