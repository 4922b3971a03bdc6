"""Every built-in scenario flown end to end through ``swerve demo`` (real ``swerve sitl`` and
``swerve fly`` processes over loopback UDP), scored from the SITL's truth log. The demos fly
``--lockstep`` (the same flight whatever else the machine is doing;
``SWERVE_FLIGHT_LOCKSTEP=0`` flies them free-running at ``SWERVE_FLIGHT_SPEEDUP``, default 8).
In lockstep the speedup is only a cap and the truth log is the same at any cap
(``tests/flight/test_lockstep.py``), so they fly capped at ``SWERVE_FLIGHT_LOCKSTEP_SPEEDUP``
(default 30): as fast as the two cores allow.

The demos run two at a time (the machine has two cores) from one module-scoped fixture; each
parametrised test waits for its own scenario's result and asserts on its ``summary.json``:
mission complete, no loss of separation, no no-fly-zone incursion, flown curvature within the
aircraft's limit κmax = 1 / min_turn_radius. The planner plans to 0.9·κmax and the setpoints
ask ArduPlane's L1 for at most 0.9·κmax, which leaves the autopilot's roll loop room to lag
and overshoot; the flown curvature (|v × a| / |v|³ of the truth track, smoothed) is held to
κmax with 2 % for the estimate.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from mission.scenario import builtin_names, load_builtin
from tests.flight.demo_run import run_demo

pytestmark = pytest.mark.flight

SPEEDUP = float(os.environ.get("SWERVE_FLIGHT_SPEEDUP", "8"))
PARALLEL = int(os.environ.get("SWERVE_FLIGHT_PARALLEL", "2"))
LOCKSTEP = os.environ.get("SWERVE_FLIGHT_LOCKSTEP", "1") != "0"  # repeatable at any load
LOCKSTEP_SPEEDUP = float(os.environ.get("SWERVE_FLIGHT_LOCKSTEP_SPEEDUP", "30"))
SCENARIOS = builtin_names()


def _fly(name: str, out: Path, extra: tuple[str, ...] = ()) -> dict:
    """Run one demo to the end (``extra``: more ``swerve demo`` arguments); return its summary
    and process facts."""
    speedup = LOCKSTEP_SPEEDUP if LOCKSTEP else SPEEDUP
    wall_limit = 120.0 + 3.0 * load_builtin(name).duration_s / min(speedup, SPEEDUP)
    r = run_demo(
        name,
        out,
        speedup=speedup,
        wall_limit_s=wall_limit,
        extra_args=(*(("--lockstep",) if LOCKSTEP else ()), *extra),
    )
    return {"returncode": r.rc, "output": r.output, "summary": r.summary, "out": r.out}


def fly_all(names, base: Path, extra: tuple[str, ...] = (), label: str = "") -> dict:
    """Fly the built-ins ``names`` (``PARALLEL`` at a time, ``extra`` demo arguments) into
    ``base/<name>``; print each one's FIGURES line; return their results by name."""
    t0 = time.monotonic()
    with ThreadPoolExecutor(max_workers=PARALLEL) as pool:
        futures = {name: pool.submit(_fly, name, base / name, extra) for name in names}
        results = {name: f.result() for name, f in futures.items()}
    sys.stderr.write(f"\nflew {len(names)} {label}scenarios in {time.monotonic() - t0:.0f} s\n")
    for name, result in results.items():
        sm = result["summary"] or {}
        kappa_max = 1.0 / load_builtin(name).aircraft.min_turn_radius_m
        sys.stderr.write(
            f"FIGURES {label}{name}: rc={result['returncode']} "
            f"complete={sm.get('mission_complete')} min_sep={sm.get('min_separation_m')} "
            f"LoS={sm.get('losses_of_separation')} NFZ={sm.get('nfz_incursions')} "
            f"length={sm.get('flown_length_m')} "
            f"replan_p50/p99={sm.get('replan_ms_p50')}/{sm.get('replan_ms_p99')} "
            f"kappa/kmax={(sm.get('max_flown_curvature_per_m') or 0.0) / kappa_max:.3f}\n"
        )
    return results


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    return fly_all(SCENARIOS, tmp_path_factory.mktemp("flights"))


def test_there_are_at_least_six_builtin_scenarios():
    assert len(SCENARIOS) >= 6
    for name in ("empty-leg", "static-zones", "head-on", "crossing-90", "overtaking", "crowded"):
        assert name in SCENARIOS


@pytest.mark.parametrize("name", SCENARIOS)
def test_builtin_scenario_flies_safely(flights, name):
    result = flights[name]
    summary = result["summary"]
    context = f"{name}: rc={result['returncode']}\n{result['output'][-3000:]}"
    assert summary is not None, context
    assert summary["mission_complete"], context
    assert summary["waypoints_reached"] == summary["waypoints_total"], context
    assert summary["losses_of_separation"] == 0, context
    assert summary["nfz_incursions"] == 0, context
    scenario = load_builtin(name)
    if scenario.traffic:
        assert summary["min_separation_m"] >= summary["safe_radius_m"], context
    assert result["returncode"] == 0, context
    for artefact in ("truth.jsonl", "fly.tlog", "summary.json", "report.png"):
        assert (result["out"] / artefact).stat().st_size > 0, f"{name}: {artefact} missing"


@pytest.mark.parametrize("name", SCENARIOS)
def test_builtin_scenario_flown_curvature_within_the_aircraft_limit(flights, name):
    summary = flights[name]["summary"]
    assert summary is not None, name
    kappa_max = 1.0 / load_builtin(name).aircraft.min_turn_radius_m
    assert summary["max_flown_curvature_per_m"] <= kappa_max * 1.02, (
        f"{name}: flown curvature {summary['max_flown_curvature_per_m']:.5f} /m "
        f"> 1.02 x {kappa_max:.5f} /m"
    )


def _processes_mentioning(text: str) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmdline:
            pids.append(int(entry.name))
    return pids


def test_interrupted_demo_leaves_no_process_and_a_valid_shorter_summary(tmp_path):
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        [sys.executable, "-m", "companion", "demo", "head-on", "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        # a shell that started this run in the background had SIGINT ignored, and an ignored
        # signal is inherited: the demo would never see the Ctrl-C this test sends
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline:  # wait for ~10 s of flight in the truth log
            truth = out / "truth.jsonl"
            if truth.exists() and truth.read_text().count('"sample"') > 100:
                break
            time.sleep(0.2)
        os.kill(proc.pid, signal.SIGINT)
        output, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, output
    assert _processes_mentioning(str(out)) == [], "a SITL or companion process was left behind"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended_by"] == "interrupted"
    assert not summary["mission_complete"]
    assert 5.0 < summary["sim_seconds"] < 130.0
    assert (out / "report.png").stat().st_size > 0
    assert (out / "fly.tlog").stat().st_size > 0
