"""``swerve sitl --autopilot px4`` over real loopback UDP, in lockstep: a pymavlink client
that acknowledges every tick streams offboard setpoints, enters OFFBOARD and stops streaming.

Checked on the wire and on the truth log (vehicle time): OFFBOARD is refused (as PX4:
TEMPORARILY_REJECTED + "Switching to Offboard is currently not available") without a prior
stream and with a stream younger than 1 s, accepted after it; the offboard-loss failsafe
switches to COM_OBL_RC_ACT's action within one tick after COM_OF_LOSS_T of vehicle time
since the last setpoint (Hold: loiters where it was; Return: heads home), and the PX4
parameters are read and written with PX4's bytewise int encoding.
"""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from mission.conventions import PX4_MODES, px4_mode_name
from mission.frames import ned_to_geodetic
from mission.scenario import load_builtin
from mission.truth import read_truth_log
from tests.fdm import sitl_proc

pytestmark = pytest.mark.flight

SCENARIO = load_builtin("empty-leg")
TICK_S = 0.1  # GLOBAL_POSITION_INT at 10 Hz: one lockstep tick
POINT_NE = (1500.0, 900.0)  # the offboard setpoint (loiter about it)


def _int_from_param(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


def _param_value_bytes(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]


class LockstepClient:
    """Acknowledges every tick (SYSTEM_TIME time_unix_usec 0) after sending what ``plan(t)``
    returns for it; records what the vehicle says."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.target = ("127.0.0.1", port)
        self.mav = M.MAVLink(None, 255, 190)
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True
        self.acks: list[tuple[float, object]] = []
        self.texts: list[tuple[float, str]] = []
        self.heartbeats: list[tuple[float, object]] = []
        self.params: dict[str, object] = {}
        self.setpoint_ticks: list[float] = []
        self.t_s = 0.0

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.target)

    def run(self, plan, proc, wall_timeout_s: float = 120.0) -> None:
        self.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))  # the SITL learns our port
        seen: set[int] = set()
        end = time.monotonic() + wall_timeout_s
        while time.monotonic() < end and proc.alive():
            try:
                data, _ = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            for msg in self.parser.parse_buffer(data) or []:
                if msg is None:
                    continue
                kind = msg.get_type()
                if kind == "HEARTBEAT":
                    self.heartbeats.append((self.t_s, msg))
                elif kind == "COMMAND_ACK":
                    self.acks.append((self.t_s, msg))
                elif kind == "STATUSTEXT":
                    self.texts.append((self.t_s, msg.text))
                elif kind == "PARAM_VALUE":
                    self.params[msg.param_id] = msg
                elif kind == "GLOBAL_POSITION_INT":
                    ms = int(msg.time_boot_ms)
                    if ms not in seen:  # a new tick (repeats are only re-acknowledged)
                        seen.add(ms)
                        self.t_s = ms / 1000.0
                        for out in plan(self.t_s, self):
                            if out.get_type() == "SET_POSITION_TARGET_GLOBAL_INT":
                                self.setpoint_ticks.append(self.t_s)
                            self.send(out)
                    self.send(M.MAVLink_system_time_message(0, ms))

    def close(self) -> None:
        self.sock.close()


def _set_offboard():
    return M.MAVLink_command_long_message(
        1, 1, M.MAV_CMD_DO_SET_MODE, 0,
        M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_MODES["OFFBOARD"].main, 0, 0, 0, 0, 0,
    )  # fmt: skip


def _setpoint():
    lat, lon, _ = ned_to_geodetic(POINT_NE[0], POINT_NE[1], 0.0, SCENARIO.origin)
    mask = 0b0000_1111_1111_1000  # position only (velocity, acceleration, yaw ignored)
    return M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask,
        int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)), 150.0,
        0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip


def _at(t: float, mark: float) -> bool:
    return abs(t - mark) < TICK_S / 2


def _fly(tmp_path, extra_args, plan, duration_s):
    truth = tmp_path / "truth.jsonl"
    args = ["empty-leg", "--autopilot", "px4", "--lockstep", "--speedup", "0",
            "--mavlink", "udpin:127.0.0.1:0", "--duration", str(duration_s),
            "--truth", str(truth), *extra_args]  # fmt: skip
    with sitl_proc.SitlProcess(*args) as sitl:
        assert "autopilot=px4" in sitl.ready_line
        client = LockstepClient(sitl.port("udpin"))
        try:
            client.run(plan, sitl)
        finally:
            client.close()
        assert sitl.stop() == 0, sitl.stderr()
    return client, read_truth_log(truth)


def _ack_results(client, t_mark: float) -> list[int]:
    return [a.result for t, a in client.acks if _at(t, t_mark) and a.command == 176]


def _mode_changes(log) -> list[tuple[float, str]]:
    return [(e["t_s"], e["mode"]) for e in log.events if e["what"] == "mode_change"]


STOP_S = 40.0  # the last setpoint goes out at this tick


def _offboard_plan(extra=None):
    def plan(t: float, client) -> list:
        out = list(extra(t, client)) if extra is not None else []
        if _at(t, 1.0) or _at(t, 2.5) or _at(t, 3.5):
            out.append(_set_offboard())
        if 2.0 - 1e-6 <= t <= STOP_S + 1e-6:
            out.insert(0, _setpoint())  # before the mode request of the same tick
        return out

    return plan


def _check_entry_and_loss(client, log, action: str, loss_t_s: float) -> float:
    # refused without a stream, refused with a 0.5 s stream, accepted after 1.5 s
    assert _ack_results(client, 1.0) == [M.MAV_RESULT_TEMPORARILY_REJECTED]
    assert _ack_results(client, 2.5) == [M.MAV_RESULT_TEMPORARILY_REJECTED]
    assert _ack_results(client, 3.5) == [M.MAV_RESULT_ACCEPTED]
    refusals = [x for t, x in client.texts if "Switching to Offboard is currently" in x]
    assert len(refusals) >= 1
    # the vehicle's heartbeat says OFFBOARD while the stream runs, in PX4's encoding
    during = [hb for t, hb in client.heartbeats if 4.0 <= t <= STOP_S]
    assert during and all(px4_mode_name(hb.custom_mode) == "OFFBOARD" for hb in during)
    assert all(hb.autopilot == M.MAV_AUTOPILOT_PX4 for _, hb in client.heartbeats)
    changes = _mode_changes(log)
    names = [m for _, m in changes]
    assert names[:3] == ["MISSION", "OFFBOARD", action], changes
    t_last = client.setpoint_ticks[-1]
    assert t_last == pytest.approx(STOP_S)
    t_fs = changes[2][0]
    # within one tick after COM_OF_LOSS_T of vehicle time since the last setpoint
    assert t_last + loss_t_s - 1e-6 <= t_fs <= t_last + loss_t_s + TICK_S, (t_last, t_fs)
    assert any(x == "Failsafe activated" for _, x in client.texts)
    after = [hb for t, hb in client.heartbeats if t >= t_fs + TICK_S]
    assert after and all(px4_mode_name(hb.custom_mode) == action for hb in after)
    assert all(hb.system_status == M.MAV_STATE_CRITICAL for hb in after)
    return t_fs


def test_offboard_loss_holds_after_com_of_loss_t(tmp_path):
    loss_t = 1.5
    args = ["--param", "COM_OBL_RC_ACT=5", "--param", f"COM_OF_LOSS_T={loss_t}"]
    client, log = _fly(tmp_path, args, _offboard_plan(), STOP_S + 25.0)
    t_fs = _check_entry_and_loss(client, log, "HOLD", loss_t)
    # Hold: loiters about where the failsafe engaged, at NAV_LOITER_RAD (80 m)
    i_fs = int(np.searchsorted(log.t_s, t_fs))
    here = log.own_ned[i_fs, :2]
    late = log.t_s > t_fs + 10.0
    dist = np.hypot(*(log.own_ned[late, :2] - here).T)
    assert dist.max() < 2.5 * 80.0
    assert set(np.array(log.modes)[late]) == {"HOLD"}


def test_offboard_loss_returns_with_the_action_set_over_param_set(tmp_path):
    def params(t: float, client) -> list:
        if _at(t, 0.3):  # COM_OBL_RC_ACT = 3 (Return), an INT32 written bytewise as PX4
            return [M.MAVLink_param_set_message(
                1, 1, b"COM_OBL_RC_ACT", _param_value_bytes(3), M.MAV_PARAM_TYPE_INT32
            )]  # fmt: skip
        if _at(t, 0.5):
            return [M.MAVLink_param_request_read_message(1, 1, b"COM_OF_LOSS_T", -1)]
        return []

    client, log = _fly(tmp_path, [], _offboard_plan(params), STOP_S + 90.0)
    echo = client.params["COM_OBL_RC_ACT"]
    assert echo.param_type == M.MAV_PARAM_TYPE_INT32 and _int_from_param(echo.param_value) == 3
    loss = client.params["COM_OF_LOSS_T"]
    assert loss.param_type == M.MAV_PARAM_TYPE_REAL32 and loss.param_value == pytest.approx(1.0)
    t_fs = _check_entry_and_loss(client, log, "RTL", 1.0)
    # Return: flies home (the scenario's first waypoint) and loiters there at NAV_LOITER_RAD
    home = np.array([SCENARIO.mission[0].north_m, SCENARIO.mission[0].east_m])
    i_fs = int(np.searchsorted(log.t_s, t_fs))
    d0 = math.dist(log.own_ned[i_fs, :2], home)
    assert d0 > 600.0  # it was out towards the offboard point
    late = log.t_s > t_fs + 80.0
    dist = np.hypot(*(log.own_ned[late, :2] - home).T)
    assert dist.max() < 2.0 * 80.0, dist


def test_px4_lockstep_flight_repeats_byte_for_byte(tmp_path):
    def short(t: float, client) -> list:
        out = [_setpoint()] if 1.0 - 1e-6 <= t <= 6.0 + 1e-6 else []
        if _at(t, 3.0):
            out.append(_set_offboard())
        return out

    logs = []
    for run in ("a", "b"):
        (tmp_path / run).mkdir()
        _fly(tmp_path / run, ["--param", "COM_OBL_RC_ACT=5"], short, 12.0)
        logs.append((tmp_path / run / "truth.jsonl").read_bytes())
    assert logs[0] == logs[1]
    assert b'"mode":"HOLD"' in logs[0] and b'"mode":"OFFBOARD"' in logs[0]
