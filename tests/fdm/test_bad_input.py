"""Bad input never stops the vehicle: garbage, truncated frames, bad CRCs, unknown ids, out of
range and NaN commands/setpoints over real UDP and TCP sockets are dropped or refused with the
right MAV_RESULT / MAV_MISSION error, counted, and the aircraft flies on."""

from __future__ import annotations

import math
import random
import re
import socket
import struct
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from fdm.endpoint import MavlinkFramer
from mission.transfer.driver import open_connection
from tests.fdm import sitl_proc

pytestmark = pytest.mark.flight
NAN = float("nan")


def _pack(msg, system=255, component=190) -> bytes:
    mav = M.MAVLink(None, srcSystem=system, srcComponent=component)
    return msg.pack(mav)


def _unknown_id_frame(msgid=0xBEEF1) -> bytes:
    payload = b"\x11\x22\x33"
    head = struct.pack("<BBBBBBB", 0xFD, len(payload), 0, 0, 9, 255, 190)
    body = head + struct.pack("<I", msgid)[:3] + payload
    return body + struct.pack("<H", M.x25crc(body[1:]).crc)


def _damaged_frames(rng: random.Random) -> list[bytes]:
    good = _pack(M.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
    bad_crc = bytearray(good)
    bad_crc[-2] ^= 0x5A
    return [
        bytes(rng.randrange(256) for _ in range(200)),  # garbage
        good[: len(good) // 2],  # truncated
        bytes(bad_crc),  # bad CRC
        _unknown_id_frame(),  # unknown message id
        b"\xfd\xff" + bytes(10),  # a start marker with an impossible length
    ]


def _wait(conn, clock, predicate, sim_s=15.0):
    return sitl_proc.recv_until(conn, predicate, clock, sim_s)


def _ack(conn, clock, command):
    return _wait(conn, clock, lambda m: m.get_type() == "COMMAND_ACK" and m.command == command)


def test_bad_input_is_refused_counted_and_the_flight_goes_on():
    rng = random.Random(1234)
    port = sitl_proc.free_udp_port()
    conn = open_connection(f"udpin:127.0.0.1:{port}")
    args = ["empty-leg", "--speedup", "20", "--mode", "GUIDED"]
    with sitl_proc.SitlProcess(
        *args, "--mavlink", f"udpout:127.0.0.1:{port}", "--mavlink", "tcpin:127.0.0.1:0"
    ) as sitl:
        clock = sitl_proc.SimClock()
        first = _wait(conn, clock, lambda m: m.get_type() == "GLOBAL_POSITION_INT")
        assert first is not None, sitl.stderr()
        udp, vehicle = conn.port, next(iter(conn.clients))  # the SITL's UDP address
        tcp = socket.create_connection(("127.0.0.1", sitl.port("tcpin")), timeout=5.0)
        for _ in range(20):
            for blob in _damaged_frames(rng):
                udp.sendto(blob, vehicle)
                tcp.sendall(blob)

        # out-of-range and NaN commands: each refused with the right result
        cases = [
            (M.MAV_CMD_GUIDED_CHANGE_HEADING, (0, 400.0, 1.0, 0), M.MAV_RESULT_DENIED),
            (M.MAV_CMD_GUIDED_CHANGE_HEADING, (0, NAN, 1.0, 0), M.MAV_RESULT_DENIED),
            (M.MAV_CMD_GUIDED_CHANGE_SPEED, (0, NAN, 0, 0), M.MAV_RESULT_DENIED),
            (M.MAV_CMD_GUIDED_CHANGE_SPEED, (0, 500.0, 0, 0), M.MAV_RESULT_DENIED),
            (M.MAV_CMD_DO_SET_MODE, (1, 99, 0, 0), M.MAV_RESULT_FAILED),
            (M.MAV_CMD_DO_SET_MODE, (1, NAN, 0, 0), M.MAV_RESULT_DENIED),
            (M.MAV_CMD_COMPONENT_ARM_DISARM, (0, 0, 0, 0), M.MAV_RESULT_FAILED),  # flying
            (M.MAV_CMD_DO_FLIGHTTERMINATION, (1, 0, 0, 0), M.MAV_RESULT_UNSUPPORTED),
            (31337, (0, 0, 0, 0), M.MAV_RESULT_UNSUPPORTED),
        ]
        for command, params, expected in cases:
            conn.mav.command_long_send(1, 1, command, 0, *params, 0, 0, 0)
            ack = _ack(conn, clock, command)
            assert ack is not None and ack.result == expected, (command, params, ack)
        # DO_REPOSITION to latitude 95 deg and with a NaN altitude
        for x, z in ((950_000_000, 100.0), (-198_600_000, NAN)):
            conn.mav.command_int_send(
                1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
                -1, 1, 0, 0, x, -439_600_000, z,
            )  # fmt: skip
            ack = _ack(conn, clock, M.MAV_CMD_DO_REPOSITION)
            assert ack is not None and ack.result == M.MAV_RESULT_DENIED
        # NaN setpoints: guided item (MISSION_ACK error), position target and param (ignored)
        conn.mav.mission_item_int_send(
            1, 1, 0, 6, 16, 2, 1, 0, 0, 0, 0, -198_600_000, -439_600_000, NAN
        )
        mack = _wait(conn, clock, lambda m: m.get_type() == "MISSION_ACK")
        assert mack is not None and mack.type == M.MAV_MISSION_INVALID_PARAM7
        conn.mav.set_position_target_global_int_send(
            0, 1, 1, 6, 0, 0, 0, NAN, 0, 0, 0, 0, 0, 0, NAN, NAN
        )
        conn.mav.param_set_send(1, 1, b"WP_LOITER_RAD", NAN, M.MAV_PARAM_TYPE_REAL32)
        pv = _wait(conn, clock, lambda m: m.get_type() == "PARAM_VALUE")
        assert pv is not None and pv.param_value == 60.0
        # an upload with a NaN parameter is rejected with the parameter's MAV_MISSION error
        conn.mav.mission_count_send(1, 1, 2, M.MAV_MISSION_TYPE_MISSION)
        req = _wait(conn, clock, lambda m: m.get_type() == "MISSION_REQUEST_INT")
        assert req is not None and req.seq == 0
        conn.mav.mission_item_int_send(
            1, 1, 0, 0, 16, 0, 1, 0, 0, 0, 0, -198_700_000, -439_600_000, 850.0
        )  # noqa: E501
        req = _wait(conn, clock, lambda m: m.get_type() == "MISSION_REQUEST_INT" and m.seq == 1)
        conn.mav.mission_item_int_send(
            1, 1, 1, 6, 16, 0, 1, NAN, 0, 0, 0, -198_600_000, -439_600_000, 100.0
        )  # noqa: E501
        mack = _wait(conn, clock, lambda m: m.get_type() == "MISSION_ACK")
        assert mack is not None and mack.type == M.MAV_MISSION_INVALID_PARAM1

        # still answering on both links ...
        conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        ack = _ack(conn, clock, M.MAV_CMD_REQUEST_MESSAGE)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        tcp.sendall(_pack(M.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)))
        framer, got, deadline = MavlinkFramer(), [], time.monotonic() + 20.0
        while time.monotonic() < deadline and not any(
            m.get_type() == "COMMAND_ACK" and m.command == 512 for m in got
        ):
            got.extend(framer.feed(tcp.recv(65536)))
        assert any(m.get_type() == "COMMAND_ACK" and m.command == 512 for m in got)
        tcp.close()
        # ... and flying: GUIDED, level, at speed, 60 s of sim time later
        later = _wait(conn, clock, lambda m: False, sim_s=60.0)
        assert later is None
        hb = _wait(conn, clock, lambda m: m.get_type() == "HEARTBEAT" and m.type == 1)
        assert hb.custom_mode == 15 and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        pos = _wait(conn, clock, lambda m: m.get_type() == "GLOBAL_POSITION_INT")
        vfr = _wait(conn, clock, lambda m: m.get_type() == "VFR_HUD")
        assert abs(pos.relative_alt / 1000.0 - 120.0) < 10.0
        assert abs(vfr.airspeed - 23.0) < 3.0
        assert pos.time_boot_ms > first.time_boot_ms + 60_000
        assert sitl.stop() == 0
        summary = sitl.stderr()
    conn.close()
    stats = dict(re.findall(r"(\w+)=(\d+)", summary.splitlines()[-1]))
    assert int(stats["garbage_bytes"]) >= 2 * 20 * 200 * 0.9  # nearly all garbage bytes
    assert int(stats["dropped"]) >= 2 * 20 * 2  # truncated/bad CRC/unknown, both links
    assert math.isfinite(float(stats["rx"]))
