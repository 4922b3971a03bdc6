"""A signed ``swerve sitl`` process over real loopback UDP: unsigned commands (mode change, arm,
DO_REPOSITION, mission upload) are refused, a captured signed command replayed is refused, a
forged far-future timestamp on the ground station's stream does not lock it out, and the
mission tool works with the key and fails without it."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from mission.signing import Signing, load_key
from tests.fdm import sitl_proc
from tests.security.support import Peer, acks, mode_command, write_key

pytestmark = pytest.mark.flight

AUTO, LOITER, GUIDED = 10, 12, 15


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("signed-sitl")
    key_file = write_key(tmp / "key")
    args = ["empty-leg", "--speedup", "2", "--mavlink", "udpin:127.0.0.1:0"]
    with sitl_proc.SitlProcess(*args, "--signing-key", key_file) as sitl:
        yield sitl, load_key(key_file), key_file


def _peer(vehicle, key="vehicle's"):
    sitl, vkey, _ = vehicle
    peer = Peer(("127.0.0.1", sitl.port("udpin")), vkey if key == "vehicle's" else key)
    peer.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    return peer


def _mode(peer) -> int:
    hb = peer.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 10.0)
    assert hb is not None
    return hb.custom_mode


def _set_mode(peer, mode: int) -> None:
    peer.send(mode_command(mode))
    ack = peer.wait(lambda m: m.get_type() == "COMMAND_ACK", 5.0)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED


def test_everything_the_vehicle_sends_is_signed_with_the_key(vehicle):
    peer = _peer(vehicle)
    try:
        msgs = peer.collect(1.5)
        check = Signing(vehicle[1], clock=time.time)
        assert len(msgs) > 10
        assert all(check.check(bytes(m.get_msgbuf())) == "ok" for m in msgs)
    finally:
        peer.close()


def test_unsigned_commands_are_refused(vehicle):
    gcs = _peer(vehicle)
    try:
        assert _mode(gcs) == AUTO
        reposition = M.MAVLink_command_int_message(
            1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
            -1, 1, 0, 0, -198600000, -439600000, 150.0,
        )  # fmt: skip
        disarm = M.MAVLink_command_long_message(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)
        count = M.MAVLink_mission_count_message(1, 1, 2, 0)
        for msg in (mode_command(LOITER), disarm, reposition, count):
            gcs.send(msg, signed=False)
        replies = gcs.collect(2.0)
        assert acks(replies) == []
        assert not [m for m in replies if m.get_type().startswith("MISSION_REQUEST")]
        heartbeats = [m for m in replies if m.get_type() == "HEARTBEAT"]
        assert heartbeats and all(m.custom_mode == AUTO for m in heartbeats)
        assert all(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED for m in heartbeats)
        # the same commands signed are obeyed (the refusal was the signature's)
        _set_mode(gcs, LOITER)
        assert _mode(gcs) == LOITER
        _set_mode(gcs, AUTO)
    finally:
        gcs.close()


def test_wrong_key_commands_are_refused(vehicle):
    intruder = _peer(vehicle, key=bytes(range(32)))
    try:
        intruder.send(mode_command(LOITER))
        replies = intruder.collect(1.5)
        assert acks(replies) == [] and _mode(intruder) == AUTO
    finally:
        intruder.close()


def test_a_replayed_signed_command_is_refused(vehicle):
    gcs = _peer(vehicle)
    try:
        captured = gcs.frame(mode_command(LOITER))
        gcs.send_raw(captured)
        assert acks([gcs.wait(lambda m: m.get_type() == "COMMAND_ACK", 5.0)]) == [0]
        _set_mode(gcs, AUTO)
        gcs.drain()
        gcs.send_raw(captured)  # the attacker's copy, sent again
        replies = gcs.collect(1.5)
        assert acks(replies) == []
        assert _mode(gcs) == AUTO
    finally:
        gcs.close()


def test_a_forged_far_future_timestamp_does_not_lock_out_the_ground_station(vehicle):
    gcs = _peer(vehicle)
    try:
        _set_mode(gcs, AUTO)
        gcs.send_raw(gcs.forged(mode_command(LOITER)))  # our stream, 10 years ahead, bad key
        assert acks(gcs.collect(1.0)) == [] and _mode(gcs) == AUTO
        _set_mode(gcs, GUIDED)  # the genuine sender's next command still gets through
        _set_mode(gcs, AUTO)
    finally:
        gcs.close()


def _mission(*args, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", "companion", "mission", *args],
        capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


def test_mission_tool_needs_the_key(vehicle, tmp_path):
    sitl, _, key_file = vehicle
    url = f"udpout:127.0.0.1:{sitl.port('udpin')}"
    plan = tmp_path / "m.waypoints"
    got = _mission("download", str(plan), "--connect", url, "--signing-key", key_file)
    assert got.returncode == 0, got.stderr
    assert "downloaded mission: 2 items" in got.stderr
    refused = _mission("upload", str(plan), "--connect", url, "--type", "mission")
    assert refused.returncode == 1, refused.stderr
    assert "uploaded" not in refused.stderr
    done = _mission("upload", str(plan), "--connect", url, "--signing-key", key_file)
    assert done.returncode == 0, done.stderr
    assert "uploaded mission: 2 items" in done.stderr
