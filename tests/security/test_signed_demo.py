"""``swerve demo head-on`` flies signed by default (a fresh 0600 key in its out dir, given to
both processes) and passes; every frame the companion sent and received was signed, none
dropped."""

from __future__ import annotations

import json
import stat
import subprocess
import sys

import pytest

from companion.logs import read_planner_log, read_tlog
from mission.signing import Signing, load_key

pytestmark = [pytest.mark.flight, pytest.mark.slow]


def test_signed_demo_head_on_flies_and_passes(tmp_path):
    out = tmp_path / "demo"
    proc = subprocess.run(
        [sys.executable, "-m", "companion", "demo", "head-on", "--out", str(out), "--quiet"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "PASS head-on" in proc.stdout
    key_file = out / "signing.key"
    assert stat.S_IMODE(key_file.stat().st_mode) == 0o600
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mission_complete"] and summary["losses_of_separation"] == 0
    exit_record = read_planner_log(out / "planner.jsonl")[-1]
    link = exit_record["link"]
    assert link["signing_ok"] > 1000 and link["signing_tx"] == link["tx"]
    dropped = ("signing_unsigned", "signing_bad_signature", "signing_replay", "signing_stale")
    assert all(link.get(name, 0) == 0 for name in dropped), link
    # the tlog: every frame both ways verifies with the demo's key
    check = Signing(load_key(key_file), clock=lambda: 0.0)  # no window: a log read later
    frames = [bytes(m.get_msgbuf()) for _, m in read_tlog(out / "fly.tlog")]
    verdicts = {check.check(f) for f in frames}
    assert len(frames) > 1000 and verdicts == {"ok"}, verdicts
