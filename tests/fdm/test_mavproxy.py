"""A real, unmodified client: MAVProxy in --non-interactive mode lists the vehicle's waypoints
(``wp list``) and changes its mode (``mode LOITER``) against swerve sitl over TCP.

Skipped (with the reason) when MAVProxy is not importable in this environment.
"""

from __future__ import annotations

import importlib.util
import re
import selectors
import subprocess
import sys
import time

import pytest

from mission.truth import read_truth_log
from tests.fdm import sitl_proc

if importlib.util.find_spec("MAVProxy") is None:
    pytest.skip("MAVProxy is not installed (pip install MAVProxy)", allow_module_level=True)


pytestmark = pytest.mark.flight


def _read_until(proc, done, timeout_s: float) -> str:
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    text = ""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not done(text):
        if sel.select(timeout=0.2):
            line = proc.stdout.readline()
            if not line:
                break
            text += line
    return text


def test_mavproxy_lists_waypoints_and_changes_mode(tmp_path):
    truth = tmp_path / "truth.jsonl"
    args = ["empty-leg", "--speedup", "5", "--mavlink", "tcpin:127.0.0.1:0"]
    with sitl_proc.SitlProcess(*args, "--truth", str(truth)) as sitl:
        port = sitl.port("tcpin")
        proxy = subprocess.Popen(
            [
                sys.executable, "-m", "MAVProxy.mavproxy", f"--master=tcp:127.0.0.1:{port}",
                "--non-interactive", f"--state-basedir={tmp_path}",
                # repeated (wall time): --cmd runs before the vehicle is detected
                "--cmd=repeat add 1 wp list; repeat add 1 mode LOITER",
            ],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path,
        )  # fmt: skip
        try:

            def done(text: str) -> bool:
                return "Saved 2 waypoints" in text and "Mode LOITER" in text

            out = _read_until(proxy, done, 90.0)
        finally:
            proxy.kill()
            proxy.wait(timeout=10)
            proxy.stdout.close()
        assert "Detected vehicle 1:1" in out, out
        assert "Saved 2 waypoints" in out, out
        # the listing: home (seq 0: frame GLOBAL, AMSL) then the scenario waypoint (relative)
        rows = [
            (int(c), int(f), float(lat), float(lon), float(alt))
            for c, f, lat, lon, alt in re.findall(
                r"(\d+) (\d+) (-?\d+\.\d+) (-?\d+\.\d+) (-?\d+\.\d+) p1=", out
            )
        ]
        assert len(rows) >= 2, out  # (the listing may repeat)
        assert rows[0] == (16, 0, -19.87, -43.96, 850.0)
        assert rows[1][:2] == (16, 6) and rows[1][4] == 120.0
        assert rows[1][2] == pytest.approx(-19.87 + 2500.0 / 110_760.0, abs=1e-4)  # 2.5 km north
        assert "DO_SET_MODE: ACCEPTED" in out, out
        assert "Mode LOITER" in out, out
        assert sitl.stop() == 0
    # mode-change events (written with the HEARTBEAT that announced the mode), not samples
    modes = [e["mode"] for e in read_truth_log(truth).events if e["what"] == "mode_change"]
    assert modes[0] == "AUTO" and modes[-1] == "LOITER"
