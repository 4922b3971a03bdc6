"""Run ``swerve demo`` as a subprocess to the end, for the flight tests.

One helper for every flight test that flies a whole demo (:func:`run_demo`; :func:`start_demo`
to fly one in the background meanwhile): it starts ``python -m companion demo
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
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["DemoResult", "DemoRun", "run_demo", "start_demo"]

_LOGS = ("fly.log", "fly-restart.log", "sitl.log")


@dataclass(frozen=True)
class DemoResult:
    rc: int
    output: str
    summary: dict | None
    out: Path
    context: str


class DemoRun:
    """A ``swerve demo`` started by :func:`start_demo`: :meth:`wait` for its result, or
    :meth:`stop` it (a no-op once it has ended)."""

    def __init__(self, target: str | Path, out: Path, cmd: list[str]):
        self.target, self.out = target, out
        self._output = tempfile.TemporaryFile(mode="w+")  # no pipe to fill meanwhile
        self._t0 = time.monotonic()
        self.proc = subprocess.Popen(
            cmd, stdout=self._output, stderr=subprocess.STDOUT, text=True, start_new_session=True
        )

    def stop(self) -> None:
        """SIGINT (the demo stops its own ``sitl`` and ``fly`` children and writes what it
        has), then SIGKILL by PID after 30 s."""
        if self.proc.poll() is not None:
            return
        os.kill(self.proc.pid, signal.SIGINT)
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()

    def wait(self, wall_limit_s: float) -> DemoResult:
        """The result, once the demo ends or ``wall_limit_s`` after its start (then stopped)."""
        try:
            self.proc.wait(timeout=max(wall_limit_s - (time.monotonic() - self._t0), 0.0))
        except subprocess.TimeoutExpired:
            self.stop()
        self._output.seek(0)
        output = self._output.read()
        out = self.out
        summary_path = out / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
        context = f"{self.target}: rc={self.proc.returncode}\n{output[-3000:]}"
        for log in _LOGS:
            if (out / log).exists():
                context += f"\n--- {log}:\n" + (out / log).read_text(errors="replace")[-1500:]
        return DemoResult(self.proc.returncode, output, summary, out, context)


def start_demo(
    target: str | Path, out: Path, *, speedup: float, extra_args: tuple[str, ...] = ()
) -> DemoRun:
    """Start flying ``target`` (a built-in scenario name or a scenario file) with ``swerve
    demo``; it runs on while the caller does other things."""
    cmd = [sys.executable, "-m", "companion", "demo", str(target), "--out", str(out)]
    cmd += ["--speedup", f"{speedup:g}", "--quiet", *extra_args]
    return DemoRun(target, out, cmd)


def run_demo(
    target: str | Path,
    out: Path,
    *,
    speedup: float,
    wall_limit_s: float,
    extra_args: tuple[str, ...] = (),
) -> DemoResult:
    """Fly ``target`` (a built-in scenario name or a scenario file) with ``swerve demo``."""
    run = start_demo(target, out, speedup=speedup, extra_args=extra_args)
    try:
        return run.wait(wall_limit_s)
    finally:
        run.stop()
