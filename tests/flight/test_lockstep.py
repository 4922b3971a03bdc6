"""Repeatable flights: ``swerve demo head-on --lockstep`` flown twice gives the same truth log
byte for byte (SHA-256) — once alone at 8x, once at 20x with a CPU-burning process beside it
(started here, killed by PID) — and a short ``swerve bench soak`` leaves complete, parseable
logs after SIGTERM."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.flight, pytest.mark.slow]


def _demo(out, speedup: float) -> str:
    cmd = [sys.executable, "-m", "companion", "demo", "head-on", "--lockstep"]
    cmd += ["--speedup", f"{speedup:g}", "--out", str(out), "--quiet"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mission_complete"] and summary["losses_of_separation"] == 0
    records = [json.loads(x) for x in (out / "planner.jsonl").read_text().splitlines()]
    assert not any(r.get("late") for r in records)  # every replan applied at its vehicle time
    return hashlib.sha256((out / "truth.jsonl").read_bytes()).hexdigest()


def test_lockstep_demo_truth_log_is_identical_under_load_and_at_another_speedup(tmp_path):
    first = _demo(tmp_path / "alone", 8.0)
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        second = _demo(tmp_path / "loaded", 20.0)
    finally:
        os.kill(burner.pid, signal.SIGKILL)
        burner.wait(10)
    assert first == second


def test_short_soak_reports_and_leaves_complete_logs(tmp_path):
    from companion.bench.soak import run

    result = run(duration_s=90.0, out_dir=tmp_path)
    for key in (
        "vehicle_s",
        "fly_rss_growth_pct",
        "sitl_rss_growth_pct",
        "rss_mb",
        "max_setpoint_gap_s",
        "replan_ms_p99",
        "exceptions",
        "data",
        "return_codes",
        "pass",
    ):
        assert key in result, key
    assert result["vehicle_s"] >= 90.0
    assert result["exceptions"] == 0
    assert result["return_codes"] == {"fly": 0, "sitl": 0}
    data = result["data"]
    assert data["tlog_complete"] and data["tlog_bad"] == 0
    assert data["truth_complete"] and data["planner_complete"]
    assert result["max_setpoint_gap_s"] <= 0.5
    assert result["intruders_flown"] >= 15
