"""``--sim sitl``: each (encounter, arm) flown by real ``swerve sitl`` + ``swerve fly`` processes.

Input: the jobs (their scenario files are already in the campaign directory), the number of
flights at once, a speedup. Each job runs ``swerve demo <encounter file> --out
DIR/sitl/<id>/<arm> --speedup N --lockstep --quiet`` (``--no-vo`` for the ``no-vo`` arm;
lockstep, so a row is the same at any load and number of flights at once) in its own
session — the demo starts the SITL and the companion on free loopback ports and stops them
by PID — and its row is built from the demo's ``summary.json`` (``mission.scoring.score`` of
the SITL's truth log, replan latencies from the planner log) and the truth log's track
(``max_deviation_m``, :func:`mission.encounters.max_deviation_m`). Only the ``swerve`` and
``no-vo`` arms exist in the SITL: the companion has no unmitigated or AP_Avoidance mode.

Ctrl-C: every running demo gets SIGINT (it stops its own children), is waited for, and its
row is not written; False is returned. A demo that overruns its wall limit is stopped the same
way and gives an ``error`` row.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path

from companion.campaign.arms import SITL_ARMS
from companion.campaign.rows import Job, error_row, outcome_row

__all__ = ["run_sitl", "demo_command"]


def demo_command(scenario_file: Path, out: Path, arm: str, speedup: float) -> list[str]:
    """The ``swerve demo`` command that flies one SITL job."""
    if arm not in SITL_ARMS:
        raise ValueError(f"arm {arm!r} cannot fly in the SITL (SITL arms: {', '.join(SITL_ARMS)})")
    cmd = [
        sys.executable,
        "-m",
        "companion",
        "demo",
        str(scenario_file),
        "--out",
        str(out),
        "--speedup",
        f"{speedup:g}",
        "--lockstep",
        "--quiet",
    ]
    if arm == "no-vo":
        cmd.append("--no-vo")
    return cmd


class _Flights:
    """The demo processes running now (so Ctrl-C can stop each by PID)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.procs: dict[int, subprocess.Popen] = {}
        self.stopping = False

    def stop_all(self) -> None:
        with self.lock:
            self.stopping = True
            procs = list(self.procs.values())
        for p in procs:
            _interrupt(p)


def _interrupt(proc: subprocess.Popen, grace_s: float = 30.0) -> None:
    if proc.poll() is None:
        try:
            os.kill(proc.pid, signal.SIGINT)  # the demo stops its SITL and companion on SIGINT
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _fly(job: Job, out_dir: Path, speedup: float, flights: _Flights) -> dict | None:
    from mission.encounters import max_deviation_m
    from mission.scenario import load_scenario
    from mission.truth import read_truth_log

    t0 = time.perf_counter()
    scenario_file = Path(job.scenario_file)
    if not scenario_file.is_absolute():
        scenario_file = out_dir / scenario_file
    run_dir = out_dir / "sitl" / job.encounter / job.arm
    scenario = load_scenario(scenario_file)
    wall_limit = 120.0 + 3.0 * scenario.duration_s / speedup
    with flights.lock:
        if flights.stopping:
            return None
        proc = subprocess.Popen(
            demo_command(scenario_file, run_dir, job.arm, speedup),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        flights.procs[proc.pid] = proc
    try:
        try:
            output, _ = proc.communicate(timeout=wall_limit)
        except subprocess.TimeoutExpired:
            _interrupt(proc)
            return error_row(
                job, f"demo overran its {wall_limit:.0f} s wall limit", time.perf_counter() - t0
            )
    finally:
        with flights.lock:
            flights.procs.pop(proc.pid, None)
    if flights.stopping:
        return None
    summary_path = run_dir / "summary.json"
    if proc.returncode not in (0, 1) or not summary_path.exists():
        tail = (output or "").strip().splitlines()[-3:]
        return error_row(
            job, f"demo exited {proc.returncode}: {' | '.join(tail)}", time.perf_counter() - t0
        )
    summary = json.loads(summary_path.read_text())
    log = read_truth_log(run_dir / "truth.jsonl")
    reached = summary.get("waypoint_reached_s") or []
    until = reached[-1] if summary["mission_complete"] and reached else None
    dev = max_deviation_m(log.own_ned[:, :2], scenario, until, log.t_s)
    row = outcome_row(job, summary, None, dev, time.perf_counter() - t0)
    row["sitl_dir"] = str(run_dir.relative_to(out_dir))
    row["ended_by"] = summary.get("ended_by")
    return row


def run_sitl(
    jobs: Iterable[Job],
    out_dir: Path,
    workers: int,
    on_row: Callable[[dict], None],
    *,
    speedup: float = 8.0,
) -> bool:
    """Fly ``jobs`` ``workers`` at a time; ``on_row`` per finished flight. False if
    interrupted."""
    todo = list(jobs)  # (drawing them all writes their scenario files: the flights read those)
    for job in todo:
        if job.arm not in SITL_ARMS:
            raise ValueError(
                f"arm {job.arm!r} cannot fly in the SITL (only {', '.join(SITL_ARMS)})"
            )
    flights = _Flights()
    pool = ThreadPoolExecutor(max_workers=max(1, workers))
    running: set = set()
    try:
        while todo or running:
            while todo and len(running) < max(1, workers):
                running.add(pool.submit(_fly, todo.pop(0), out_dir, speedup, flights))
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                row = fut.result()
                if row is not None:
                    on_row(row)
    except KeyboardInterrupt:
        flights.stop_all()
        pool.shutdown(wait=True, cancel_futures=True)
        return False
    pool.shutdown(wait=True)
    return True
