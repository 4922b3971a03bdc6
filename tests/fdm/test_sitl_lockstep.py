"""The SITL's lockstep protocol over real loopback UDP (fdm.sim): vehicle time stands still
until a tick is acknowledged with SYSTEM_TIME(time_unix_usec 0), the tick's telemetry is sent
again while it waits, a real-time SYSTEM_TIME is no ack, commands sent before the ack are
handled at the tick, and with no ack at all the guard stops the run instead of hanging."""

from __future__ import annotations

import socket
import threading
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fdm.endpoint import EndpointSet
from fdm.sim import Sitl
from mission.scenario import load_builtin


class Peer:
    """A companion stand-in on a UDP socket: sends to the SITL, collects what comes back."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.target = ("127.0.0.1", port)
        self.mav = mavlink.MAVLink(None, 1, 191)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.target)

    def receive(self, wall_s: float) -> list:
        out, end = [], time.monotonic() + wall_s
        while time.monotonic() < end:
            try:
                data, _ = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            out.extend(m for m in self.parser.parse_buffer(data) or [] if m is not None)
        return out

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def sitl_and_peer():
    endpoints = EndpointSet.open(["udpin:127.0.0.1:0"])
    port = int(endpoints.urls[0].rsplit(":", 1)[1])
    warnings: list[str] = []
    sitl = Sitl(
        load_builtin("head-on"),
        endpoints=endpoints,
        lockstep=True,
        lockstep_timeout_s=3.0,
        lockstep_resend_s=0.1,
        on_warning=warnings.append,
    )
    stop = threading.Event()
    thread = threading.Thread(
        target=lambda: sitl.run(speedup=0, should_stop=stop.is_set), daemon=True
    )
    peer = Peer(port)
    peer.send(mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))  # the SITL learns our port
    thread.start()
    yield sitl, peer, warnings, thread
    stop.set()
    thread.join(5.0)
    peer.close()
    sitl.close()


def _gpi_times(msgs) -> list[int]:
    return [m.time_boot_ms for m in msgs if m.get_type() == "GLOBAL_POSITION_INT"]


def test_vehicle_time_waits_for_the_ack_and_the_tick_is_resent(sitl_and_peer):
    sitl, peer, _, _ = sitl_and_peer
    msgs = peer.receive(0.5)
    assert _gpi_times(msgs).count(0) >= 3  # the t = 0 tick, sent again while waiting
    assert sitl.state.t_s == 0.0
    peer.send(mavlink.MAVLink_system_time_message(1_700_000_000_000_000, 0))  # real time: no ack
    assert _gpi_times(peer.receive(0.3)) and sitl.state.t_s == 0.0
    acked = 0
    for _ in range(20):  # acknowledge every tick: 20 ticks of 100 ms
        peer.send(mavlink.MAVLink_system_time_message(0, acked))
        times = [t for t in _gpi_times(peer.receive(0.15)) if t > acked]
        assert times, "the SITL stepped to the next tick"
        acked = times[0]
        assert acked % 100 == 0
    time.sleep(0.2)
    assert sitl.state.t_s == pytest.approx(acked / 1000.0, abs=1e-9)  # waiting at that tick
    assert acked == 2000


def test_a_command_sent_before_the_ack_is_handled_at_that_tick(sitl_and_peer):
    sitl, peer, _, _ = sitl_and_peer
    peer.receive(0.2)
    peer.send(
        mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 11, 0, 0, 0, 0, 0
        )
    )  # RTL
    peer.send(mavlink.MAVLink_system_time_message(0, 0))
    peer.receive(0.3)
    assert sitl.autopilot.mode_name == "RTL"
    assert sitl.state.t_s == pytest.approx(0.1)  # stepped exactly one tick after the ack


def test_no_ack_stops_the_run_after_the_guard(sitl_and_peer):
    sitl, _, warnings, thread = sitl_and_peer
    thread.join(10.0)
    assert not thread.is_alive()
    assert sitl.lockstep_timed_out and sitl.state.t_s == 0.0
    assert warnings and "no acknowledgement" in warnings[0]


def test_a_stream_re_requested_at_its_rate_keeps_its_phase():
    from fdm.telemetry import StreamScheduler

    sched = StreamScheduler({"GLOBAL_POSITION_INT": 10.0})
    steps = [k / 60.0 for k in range(61)]
    due = [t for t in steps[:13] if sched.due(t)]
    sched.set_rate("GLOBAL_POSITION_INT", 10.0, now_s=steps[13])  # a re-request, same rate
    due += [t for t in steps[13:] if sched.due(t)]
    # exactly every 6th 60 Hz step (0.1 s), no extra message and no shift after the request
    assert [round(t * 60) for t in due] == list(range(0, 61, 6))
    sched.set_rate("GLOBAL_POSITION_INT", 5.0, now_s=1.0)  # a new rate starts now
    assert sched.due(1.0 + 1 / 60) == ["GLOBAL_POSITION_INT"]


@pytest.mark.parametrize(
    "argv",
    [
        ["sitl", "head-on", "--lockstep", "--lockstep-timeout", "0"],
        ["sitl", "head-on", "--lockstep", "--lockstep-timeout", "nan"],
        ["bench", "planner", "--duration-s", "10"],
        ["bench", "soak", "--duration-s", "-5"],
    ],
)
def test_bad_lockstep_and_soak_options_exit_2(argv):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "companion", *argv], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2, proc.stderr
    assert "--lockstep-timeout" in proc.stderr or "--duration-s" in proc.stderr
