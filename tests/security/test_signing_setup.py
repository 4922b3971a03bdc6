"""``swerve signing setup|remove`` against a real ``swerve sitl``: SETUP_SIGNING is refused
while armed (exit 1, ArduPilot's message), keys the disarmed vehicle (unsigned commands refused
from then on, signed ones obeyed) and ``remove`` switches signing off again."""

from __future__ import annotations

import subprocess
import sys

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from mission.signing import load_key
from tests.fdm import sitl_proc
from tests.security.support import Peer, acks, mode_command, write_key

pytestmark = pytest.mark.flight

LOITER, AUTO = 12, 10


def _signing(*args):
    return subprocess.run(
        [sys.executable, "-m", "companion", "signing", *args, "--timeout", "8"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip


def _command(peer, msg, signed):
    peer.drain()
    peer.send(msg, signed=signed)
    return acks(peer.collect(1.0))


def test_setup_refused_armed_then_keys_and_removes(tmp_path):
    key_file = write_key(tmp_path / "key", "setup passphrase")
    args = ["empty-leg", "--speedup", "2", "--mavlink", "udpin:127.0.0.1:0"]
    with sitl_proc.SitlProcess(*args) as sitl:
        port = sitl.port("udpin")
        url = f"udpout:127.0.0.1:{port}"
        refused = _signing("setup", "--connect", url, key_file)
        assert refused.returncode == 1
        assert "Won't setup signing when armed" in refused.stderr, refused.stderr
        plain = Peer(("127.0.0.1", port))
        keyed = Peer(("127.0.0.1", port), load_key(key_file), link_id=1)
        try:
            disarm = M.MAVLink_command_long_message(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)
            assert _command(plain, disarm, signed=False) == [M.MAV_RESULT_ACCEPTED]
            done = _signing("setup", "--connect", url, key_file)
            assert done.returncode == 0, done.stderr
            assert "system 1 keyed" in done.stderr
            assert _command(plain, mode_command(LOITER), signed=False) == []
            assert _command(keyed, mode_command(LOITER), signed=True) == [0]
            removed = _signing("remove", "--connect", url, "--signing-key", key_file)
            assert removed.returncode == 0, removed.stderr
            assert _command(plain, mode_command(AUTO), signed=False) == [0]
        finally:
            plain.close()
            keyed.close()
