"""A real client, MAVProxy with its signing module, against a signed ``swerve sitl`` (the key
file holds a passphrase, so ``signing key PASSPHRASE`` in MAVProxy derives the same key): keyed,
it sees the vehicle and its mode change is accepted; without the key the mode change is
refused. Skipped when MAVProxy is not importable."""

from __future__ import annotations

import importlib.util
import os
import selectors
import subprocess
import sys
import time

import pytest

from mission.truth import read_truth_log
from tests.fdm import sitl_proc
from tests.security.support import write_key

if importlib.util.find_spec("MAVProxy") is None:
    pytest.skip("MAVProxy is not installed (pip install MAVProxy)", allow_module_level=True)


pytestmark = pytest.mark.flight

PASSPHRASE = "swerve-interop-passphrase"


def _mavproxy(tmp_path, port: int, commands: str, done, timeout_s: float) -> str:
    env = dict(os.environ, HOME=str(tmp_path))  # MAVProxy reads ~/.mavproxy/signing.keys
    proc = subprocess.Popen(
        [sys.executable, "-m", "MAVProxy.mavproxy", f"--master=tcp:127.0.0.1:{port}",
         "--non-interactive", f"--state-basedir={tmp_path}", f"--cmd={commands}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path, env=env,
    )  # fmt: skip
    text = ""
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not done(text):
            if sel.select(timeout=0.2):
                line = proc.stdout.readline()
                if not line:
                    break
                text += line
    finally:
        proc.kill()
        proc.wait(timeout=10)
        proc.stdout.close()
    return text


def test_mavproxy_keyed_by_passphrase_commands_a_signed_sitl(tmp_path):
    key_file = write_key(tmp_path / "key", PASSPHRASE)
    truth = tmp_path / "truth.jsonl"
    args = ["empty-leg", "--speedup", "3", "--mavlink", "tcpin:127.0.0.1:0"]
    with sitl_proc.SitlProcess(*args, "--truth", str(truth), "--signing-key", key_file) as sitl:
        port = sitl.port("tcpin")
        # without the key: it sees the vehicle (signed frames parse) but its command is dropped
        out = _mavproxy(
            tmp_path, port, "repeat add 1 mode LOITER",
            lambda t: t.count("Got COMMAND_ACK") > 0, 15.0,
        )  # fmt: skip
        assert "Detected vehicle 1:1" in out, out
        assert "DO_SET_MODE: ACCEPTED" not in out and "Mode LOITER" not in out, out
        # keyed with the passphrase: the same command is accepted
        out = _mavproxy(
            tmp_path, port, f"signing key {PASSPHRASE}; repeat add 1 mode LOITER",
            lambda t: "Mode LOITER" in t, 60.0,
        )  # fmt: skip
        assert "Setup signing key" in out, out
        assert "DO_SET_MODE: ACCEPTED" in out and "Mode LOITER" in out, out
        assert sitl.stop() == 0
        err = sitl.stderr()
    # mode-change events (written with the HEARTBEAT that announced the mode), not samples
    modes = [e["mode"] for e in read_truth_log(truth).events if e["what"] == "mode_change"]
    assert modes[0] == "AUTO" and modes[-1] == "LOITER"
    assert "signing_unsigned=" in err and "signing_ok=" in err, err
