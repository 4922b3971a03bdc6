"""Campaigns end to end in the kinematic loop: ``swerve campaign run`` + ``report`` on the tiny
model (rows, encounter files, report), Ctrl-C then ``--resume``, and the Ray backend giving
the same rows as the local pool.

The four arms need ``companion.sim.kinematic.run_scenario(arm=...)``; a build without it flies
``swerve`` and ``no-vo`` (companion.campaign.arms.supported_arms), and these tests fly what the
build supports.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from companion.campaign.arms import supported_arms
from companion.campaign.rows import WALL_FIELDS, RowFile
from companion.cli import main
from mission.scenario import load_scenario

TINY = Path(__file__).with_name("tiny_model.yaml")
ARMS = supported_arms()
SMALL = 50  # encounters in the in-suite campaign (the issue: ~50 x 4 arms)


def _run(out: Path, count: int, arms=ARMS, *extra: str) -> int:
    return main(["campaign", "run", "--model", str(TINY), "--count", str(count), "--seed", "11",
                 "--arms", ",".join(arms), "--out", str(out), "--quiet", *extra])  # fmt: skip


def _stable(rows: list[dict]) -> list[dict]:
    return sorted(
        ({k: v for k, v in r.items() if k not in WALL_FIELDS} for r in rows),
        key=lambda r: (r["encounter"], r["arm"]),
    )


@pytest.mark.slow
def test_small_campaign_rows_and_report(tmp_path):
    # ~50 x 4 arms, as the issue asks (under a minute here on two workers, compiled loop)
    out = tmp_path / "camp"
    assert _run(out, SMALL, ARMS, "--workers", "2") == 0
    rows = RowFile(out / "rows.jsonl").read()
    assert len(rows) == SMALL * len(ARMS)
    assert {(r["index"], r["arm"]) for r in rows} == {(i, a) for i in range(SMALL) for a in ARMS}
    for r in rows:
        assert r["error"] is None, r
        assert r["sim"] == "kinematic" and r["seed"] == 11
        for k in ("losses_of_separation", "min_separation_m", "nfz_incursions",
                  "mission_complete", "flown_length_m", "max_deviation_m", "class",
                  "intruders", "legs", "wall_s"):  # fmt: skip
            assert k in r, k
        sc = load_scenario(out / r["scenario_file"])
        assert sc.name == r["encounter"] and len(sc.traffic) == r["intruders"]
    by = {(r["encounter"], r["arm"]): r for r in rows}
    if "unmitigated" in ARMS:  # with no avoidance, a conflict-class encounter loses separation
        conflict = [r for r in rows if r["arm"] == "unmitigated" and r["class"] != "clear"]
        assert sum(r["losses_of_separation"] > 0 for r in conflict) > 0.8 * len(conflict)
    swerve_los = sum(by[(e, "swerve")]["losses_of_separation"] > 0 for e, a in by if a == "swerve")
    novo_los = sum(by[(e, "no-vo")]["losses_of_separation"] > 0 for e, a in by if a == "no-vo")
    assert swerve_los <= novo_los
    assert main(["campaign", "report", str(out)]) == 0
    md = (out / "report.md").read_text()
    assert (out / "report.png").stat().st_size > 10_000
    for arm in ARMS:
        assert f"| all | {arm} | {SMALL} |" in md
    assert md.count("`swerve demo ") == 10
    figures = json.loads((out / "metrics.json").read_text())
    sw = next(s for s in figures["summary"] if s["class"] == "all" and s["arm"] == "swerve")
    assert sw["los"]["k"] == swerve_los and sw["los"]["n"] == SMALL


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _signal_after_first_row(out: Path, signum: int) -> tuple[int, str]:
    """Start a 6-encounter campaign, send ``signum`` once its first row is out; (rc, output)."""
    cmd = [sys.executable, "-m", "companion", "campaign", "run", "--model", str(TINY),
           "--count", "6", "--seed", "11", "--arms", "no-vo", "--workers", "2", "--out",
           str(out), "--quiet"]  # fmt: skip
    # SIGINT as a terminal gives it, even if this run was started in the background (SIGINT
    # ignored, and an ignored signal is inherited)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, preexec_fn=_default_sigint)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        rows = out / "rows.jsonl"
        while time.monotonic() < deadline and proc.poll() is None:
            if rows.exists() and rows.read_bytes().count(b"\n") >= 1:
                break
            time.sleep(0.2)
        os.kill(proc.pid, signum)
        output, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, output


@pytest.mark.slow
def test_sigterm_ends_a_campaign_as_ctrl_c_does(tmp_path):
    out = tmp_path / "camp"
    rc, output = _signal_after_first_row(out, signal.SIGTERM)
    data = (out / "rows.jsonl").read_bytes()
    assert data.endswith(b"\n") and all(json.loads(line) for line in data.splitlines())
    if len(data.splitlines()) < 6:  # not already finished when the signal came
        assert rc == 1 and "interrupted" in output, output


@pytest.mark.slow
def test_interrupted_campaign_leaves_whole_rows_and_resume_finishes_it(tmp_path):
    out = tmp_path / "camp"
    rc, output = _signal_after_first_row(out, signal.SIGINT)
    data = (out / "rows.jsonl").read_bytes()
    assert data.endswith(b"\n")
    partial = [json.loads(line) for line in data.splitlines()]
    if rc == 1:
        assert "interrupted" in output and 1 <= len(partial) < 6
    assert _run(out, 6, ("no-vo",), "--resume", "--workers", "2") == 0
    rows = RowFile(out / "rows.jsonl").read()
    assert sorted(r["index"] for r in rows) == list(range(6))
    assert len((out / "rows.jsonl").read_text().splitlines()) == 6  # nothing ran twice
    fresh = tmp_path / "fresh"
    assert _run(fresh, 6, ("no-vo",), "--workers", "1") == 0
    assert _stable(RowFile(fresh / "rows.jsonl").read()) == _stable(rows)


@pytest.mark.slow
def test_ray_backend_gives_the_same_rows_as_the_local_pool(tmp_path):
    pytest.importorskip("ray")
    local, on_ray = tmp_path / "local", tmp_path / "ray"
    arms = ("swerve", "no-vo")
    assert _run(local, 4, arms, "--workers", "2") == 0
    assert _run(on_ray, 4, arms, "--backend", "ray", "--workers", "2") == 0
    a = _stable(RowFile(local / "rows.jsonl").read())
    b = _stable(RowFile(on_ray / "rows.jsonl").read())
    assert len(a) == 8 and a == b
