"""The companion edge with a signing key (in-memory port, manual clocks): what it sends is
signed, what it receives is verified before anything else sees it, drops counted."""

from __future__ import annotations

import os

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.decode import Decoder, StateAssembler
from companion.link import COMPANION_LINK_ID, Link
from mission.signing import Signing, mavlink_timestamp, sign_frame, signature_fields
from tests.companion.fly_support import Autopilot, ManualClock, MemoryPort

KEY = bytes(range(100, 132))
WALL0 = 1_765_000_000.0


def _adsb(icao=0xABCDEF):
    return mavlink.MAVLink_adsb_vehicle_message(
        icao, -198700000, -439600000, 0, 900_000, 0, 2300, 0, b"FAKE", 0, 1, 0x1FF, 0
    )


def make(allow=None):
    clock = ManualClock(100.0)
    wall = ManualClock(WALL0)
    port = MemoryPort(clock)
    kwargs = {} if allow is None else {"allow_unsigned": allow}
    link = Link(
        lambda: port,
        clock=clock,
        wall_clock=wall,
        signing=Signing(KEY, clock=wall, **kwargs),
    )
    vehicle = Signing(KEY, clock=wall)  # the autopilot's own signing state

    ap = Autopilot()

    def signed(frame: bytes) -> bytes:
        return vehicle.sign(frame, 2)

    return link, port, ap, signed


def test_everything_sent_is_signed_on_our_link_id():
    link, port, ap, signed = make()
    link.poll()
    port.inbox += signed(ap.heartbeat())
    link.poll()
    assert link.connected and len(port.sent) > 3
    check = Signing(KEY, clock=lambda: WALL0)
    for frame in port.sent:
        link_id, stamp, _ = signature_fields(frame)
        assert link_id == COMPANION_LINK_ID and stamp >= mavlink_timestamp(WALL0)
        assert check.check(frame) == "ok"
    assert link.counters["signing_tx"] == len(port.sent)


def test_unsigned_heartbeat_does_not_connect():
    link, port, ap, signed = make()
    port.inbox += ap.heartbeat()
    assert link.poll() == [] and not link.connected
    assert link.counters["signing_unsigned"] == 1 and link.counters["rx"] == 0


def test_injected_adsb_unsigned_forged_and_replayed_are_dropped():
    link, port, ap, signed = make()
    port.inbox += signed(ap.heartbeat())
    link.poll()
    decoder = Decoder(1, StateAssembler(None))
    genuine = signed(ap.pack(_adsb(0x111111)))
    port.inbox += ap.pack(_adsb(0xBAD001))  # unsigned
    port.inbox += sign_frame(ap.pack(_adsb(0xBAD002)), os.urandom(32), 2, 1 << 46)  # forged
    port.inbox += genuine
    port.inbox += genuine  # replayed
    values = link.receive(decoder)
    icaos = [v.icao for v in values if hasattr(v, "icao")]
    assert icaos == [0x111111]
    c = link.counters
    assert (c["signing_unsigned"], c["signing_bad_signature"], c["signing_replay"]) == (1, 1, 1)
    assert c["signing_ok"] == 2  # the heartbeat and the genuine report


def test_forged_future_timestamp_does_not_lock_out_the_vehicle():
    link, port, ap, signed = make()
    port.inbox += signed(ap.heartbeat())
    link.poll()
    port.inbox += sign_frame(ap.heartbeat(), os.urandom(32), 2, (1 << 48) - 2)
    port.inbox += signed(ap.heartbeat())
    msgs = link.poll()
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"]
    assert link.counters["signing_bad_signature"] == 1 and link.counters["signing_ok"] == 2


def test_radio_status_is_allowed_unsigned_by_default_and_the_list_replaces_it():
    radio = mavlink.MAVLink_radio_status_message(200, 190, 50, 40, 30, 0, 0)
    link, port, ap, signed = make()
    port.inbox += signed(ap.heartbeat())
    link.poll()
    port.inbox += ap.pack(radio)
    assert [m.get_type() for m in link.poll()] == ["RADIO_STATUS"]
    assert link.counters["signing_unsigned_allowed"] == 1
    link, port, ap, signed = make(allow=frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT}))
    port.inbox += ap.heartbeat() + ap.pack(radio)
    assert [m.get_type() for m in link.poll()] == ["HEARTBEAT"]
    assert link.counters["signing_unsigned"] == 1
