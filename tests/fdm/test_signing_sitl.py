"""The SITL keyed as ArduPilot (in process, real loopback UDP): signed telemetry, unsigned
commands dropped, SETUP_SIGNING refused while armed and honoured when disarmed (all zeros: off),
an open endpoint (ArduPilot's USB channel) passes unsigned frames."""

from __future__ import annotations

import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from fdm.autopilot import LOITER
from fdm.endpoint import EndpointSet, MavlinkFramer
from mission.scenario import load_builtin
from mission.signing import Signing, mavlink_timestamp, signature_fields

KEY = bytes(range(7, 39))
OTHER = bytes(range(50, 82))


class Client:
    """A ground station on a UDP socket: packs as 255/190, signs when it has a key."""

    def __init__(self, vehicle, key=None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.vehicle = vehicle
        self.mav = M.MAVLink(None, 255, 190)
        self.signing = Signing(key, clock=time.time)
        self.framer = MavlinkFramer()
        self.frames: list[bytes] = []

    def send(self, msg, signed=True) -> None:
        frame = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        if signed:
            frame = self.signing.sign(frame, 0)
        self.sock.sendto(frame, self.vehicle)

    def drain(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return out
            for msg in self.framer.feed(data, end_of_datagram=True):
                self.frames.append(bytes(msg.get_msgbuf()))
                out.append(msg)

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def rig():
    from fdm.sim import Sitl

    eps = EndpointSet.open(["udpin:127.0.0.1:0", "udpin:127.0.0.1:0"])
    vehicle_signing = Signing(KEY, clock=time.time)
    open_url = eps.urls[1]
    eps.use_signing(vehicle_signing, [open_url])
    sitl = Sitl(load_builtin("empty-leg"), endpoints=eps)
    ports = [int(url.rsplit(":", 1)[1]) for url in eps.urls]
    clients = []

    def client(key=KEY, endpoint=0):
        c = Client(("127.0.0.1", ports[endpoint]), key)
        clients.append(c)
        c.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
        return c

    yield sitl, vehicle_signing, client
    sitl.close()
    for c in clients:
        c.close()


def _settle(sitl, seconds=0.3):
    time.sleep(0.02)
    sitl.run_for(seconds)


def _mode_cmd(mode=LOITER):
    return M.MAVLink_command_long_message(
        1, 1, M.MAV_CMD_DO_SET_MODE, 0, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, 0, 0, 0, 0, 0
    )


def _acks(msgs, command=M.MAV_CMD_DO_SET_MODE):
    return [m.result for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == command]


def test_telemetry_is_signed_with_the_key(rig):
    sitl, _, client = rig
    gcs = client()
    _settle(sitl, 1.0)
    gcs.drain()
    check = Signing(KEY, clock=time.time)
    assert len(gcs.frames) > 10
    assert all(check.check(frame) == "ok" for frame in gcs.frames)
    assert {signature_fields(f)[0] for f in gcs.frames} == {0}  # link id: endpoint index


def test_unsigned_and_wrongly_signed_commands_are_dropped(rig):
    sitl, vehicle, client = rig
    gcs = client()
    gcs.send(_mode_cmd(), signed=False)
    _settle(sitl)
    intruder = client(key=OTHER)
    intruder.send(_mode_cmd())
    _settle(sitl)
    assert sitl.autopilot.mode_name == "AUTO"
    assert _acks(gcs.drain()) == [] and _acks(intruder.drain()) == []
    assert vehicle.counters["signing_unsigned"] >= 1
    assert vehicle.counters["signing_bad_signature"] >= 2  # its heartbeat and its command
    gcs.send(_mode_cmd())
    _settle(sitl)
    assert _acks(gcs.drain()) == [M.MAV_RESULT_ACCEPTED]
    assert sitl.autopilot.mode == LOITER


def test_the_open_endpoint_passes_unsigned_commands(rig):
    sitl, vehicle, client = rig
    usb = client(key=None, endpoint=1)
    usb.send(_mode_cmd(), signed=False)
    _settle(sitl)
    msgs = usb.drain()
    assert _acks(msgs) == [M.MAV_RESULT_ACCEPTED] and sitl.autopilot.mode == LOITER
    assert vehicle.counters["signing_open_link"] >= 2
    assert {signature_fields(f)[0] for f in usb.frames} == {1}  # still signed, link id 1


def _setup(key, stamp):
    return M.MAVLink_setup_signing_message(1, 1, list(key), stamp)


def _texts(msgs):
    return [m.text for m in msgs if m.get_type() == "STATUSTEXT"]


def test_setup_signing_refused_armed_then_rekeys_and_switches_off_disarmed(rig):
    sitl, vehicle, client = rig
    gcs = client()
    stamp = mavlink_timestamp(time.time())
    gcs.send(_setup(OTHER, stamp))
    _settle(sitl)
    assert "ERROR: Won't setup signing when armed" in _texts(gcs.drain())
    assert vehicle.key == KEY and sitl.commands.counters["setup_signing_refused"] == 1
    disarm = M.MAVLink_command_long_message(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)
    gcs.send(disarm)
    _settle(sitl)
    assert not sitl.autopilot.armed
    gcs.send(_setup(OTHER, stamp), signed=False)  # unsigned: dropped before the handler
    _settle(sitl)
    assert vehicle.key == KEY
    gcs.send(_setup(OTHER, stamp))
    _settle(sitl)
    assert vehicle.key == OTHER
    gcs.drain()
    gcs.frames.clear()
    _settle(sitl, 0.5)
    gcs.drain()
    new = Signing(OTHER, clock=time.time)
    assert gcs.frames and all(new.check(f) == "ok" for f in gcs.frames)
    gcs.signing.rekey(OTHER)
    gcs.send(_setup(bytes(32), 0))
    _settle(sitl)
    assert not vehicle.enabled
    gcs.drain()
    gcs.frames.clear()
    _settle(sitl, 0.5)
    gcs.drain()
    assert gcs.frames and all(signature_fields(f) is None for f in gcs.frames)
    gcs.send(_mode_cmd(), signed=False)
    _settle(sitl)
    assert _acks(gcs.drain()) == [M.MAV_RESULT_ACCEPTED]


def test_allow_unsigned_names_only_our_endpoints():
    eps = EndpointSet.open(["udpin:127.0.0.1:0"])
    try:
        with pytest.raises(ValueError, match="udpin:127.0.0.1:9"):
            eps.use_signing(Signing(KEY, clock=time.time), ["udpin:127.0.0.1:9"])
        eps.use_signing(Signing(KEY, clock=time.time), ["udpin:127.0.0.1:0"])  # as asked
        assert eps.endpoints[0].open_link
    finally:
        eps.close()
