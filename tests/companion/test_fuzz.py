"""Fuzzing the companion's input edge with hypothesis: every message type the decoder handles
(and one it does not), with random and extreme field values — NaN, ±inf, the integer limits of
each wire type, garbage and non-ASCII strings — from random senders, packed as real MAVLink 2
frames and taken through the real path: in-memory port -> Link (framer, accept) -> Decoder ->
Runner (tracker, replans, setpoints, status). Also random bytes through the framer.

Asserted: no exception escapes, and every message is accounted for once: the link accepted it
or counted its drop; every accepted message was counted by the decoder as accepted, of no use,
or rejected; every ADS-B report the decoder passed on was accepted by the tracker or counted
under one rejection reason; the planner never saw a non-finite track or more than the cap.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.link import DROP_COUNTERS, Link
from companion.tracker import TrackerConfig
from tests.companion.fly_support import MemoryPort
from tests.companion.test_fly_runner import InlineWorker, StraightPlanner, setup

#: every message type Decoder.decode turns into a value or uses, plus one it does not
FUZZED = [
    mavlink.MAVLink_heartbeat_message,
    mavlink.MAVLink_global_position_int_message,
    mavlink.MAVLink_attitude_message,
    mavlink.MAVLink_vfr_hud_message,
    mavlink.MAVLink_home_position_message,
    mavlink.MAVLink_adsb_vehicle_message,
    mavlink.MAVLink_command_ack_message,
    mavlink.MAVLink_param_value_message,
    mavlink.MAVLink_statustext_message,
    mavlink.MAVLink_mission_count_message,
    mavlink.MAVLink_mission_item_int_message,
    mavlink.MAVLink_mission_item_message,
    mavlink.MAVLink_mission_request_message,
    mavlink.MAVLink_mission_request_int_message,
    mavlink.MAVLink_mission_ack_message,
    mavlink.MAVLink_mission_current_message,
    mavlink.MAVLink_mission_item_reached_message,
    mavlink.MAVLink_sys_status_message,
]

_INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
    "uint8_t_mavlink_version": (0, 2**8 - 1),
}
_EXTREME_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 3.4e38, -3.4e38, 1e-45]


def _integer(kind: str):
    lo, hi = _INT_RANGES[kind]
    return st.one_of(st.sampled_from([lo, hi, 0, 1, hi // 2]), st.integers(lo, hi))


def _scalar(kind: str):
    if kind == "char":
        raise AssertionError("char arrays are drawn whole")
    if kind in ("float", "double"):
        width = 32 if kind == "float" else 64
        return st.one_of(st.sampled_from(_EXTREME_FLOATS), st.floats(width=width))
    return _integer(kind)


@st.composite
def fuzzed_message(draw, cls=None):
    """Any of :data:`FUZZED` with every field drawn over its wire type."""
    cls = cls or draw(st.sampled_from(FUZZED))
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    args = []
    for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = lengths[name]
        if kind == "char":
            args.append(draw(st.binary(max_size=max(n, 1))))
        elif n:
            args.append(draw(st.lists(_scalar(kind), min_size=n, max_size=n)))
        else:
            args.append(draw(_scalar(kind)))
    return cls(*args)


# the fake vehicle's origin, where plausible traffic and positions are drawn
LAT0, LON0 = -198700000, -439600000


@st.composite
def plausible_adsb(draw):
    """ADS-B near the vehicle from a few addresses: reaches the tracker's deeper rules
    (teleports, restarts, source binding, the cap) that random fields rarely pass."""
    return mavlink.MAVLink_adsb_vehicle_message(
        draw(st.integers(1, 6)),
        LAT0 + draw(st.integers(-200000, 200000)),
        LON0 + draw(st.integers(-200000, 200000)),
        1,
        draw(st.integers(800000, 1500000)),
        draw(st.integers(0, 35999)),
        draw(st.integers(0, 40000)),
        draw(st.integers(-3000, 3000)),
        draw(st.binary(max_size=9)),
        1,
        draw(st.sampled_from([0, 0, 1, 2, 9])),
        draw(st.sampled_from([0x1FF, 0x1F, 0x1, 0x3, 0x7, 0xF])),
        1200,
    )


@st.composite
def plausible_position(draw, t_ms):
    """A GLOBAL_POSITION_INT near the origin: ticks the runner's loops (vehicle time moves on,
    and sometimes back, as after a reboot)."""
    return mavlink.MAVLink_global_position_int_message(
        t_ms,
        LAT0 + draw(st.integers(-20000, 20000)),
        LON0 + draw(st.integers(-20000, 20000)),
        970000,
        120000,
        draw(st.integers(-3000, 3000)),
        draw(st.integers(-3000, 3000)),
        0,
        draw(st.integers(0, 65535)),
    )


@st.composite
def fuzz_batch(draw):
    """A list of (message, source system, source component): random messages, plausible
    traffic and positions, mostly from the vehicle's system id (1) so they pass the link."""
    out = []
    t_ms = 600
    for _ in range(draw(st.integers(1, 60))):
        pick = draw(st.integers(0, 9))
        if pick < 4:
            msg = draw(fuzzed_message())
            src = draw(st.sampled_from([1, 1, 1, 2, 255, 0]))
            comp = draw(st.sampled_from([1, 1, 156, 191, 0, 255]))
        elif pick < 7:
            msg = draw(plausible_adsb())
            src, comp = draw(st.sampled_from([(1, 1), (1, 1), (1, 1), (1, 156), (2, 1)]))
        else:
            t_ms += draw(st.sampled_from([100, 100, 100, 200, 1000, -3000]))
            t_ms = max(t_ms, 0)
            msg = draw(plausible_position(t_ms))
            src, comp = 1, 1
        out.append((msg, src, comp))
    return out


def _pack(msg, src: int, comp: int) -> bytes:
    return msg.pack(mavlink.MAVLink(None, src, comp))


class CheckingPlanner(StraightPlanner):
    """The test's planner: records what it was given (finite, capped tracks are asserted)."""

    def __init__(self):
        super().__init__()
        self.max_tracks_seen = 0
        self.bad_tracks = 0

    def replan(self, state, tracks, now_s):
        self.max_tracks_seen = max(self.max_tracks_seen, len(tracks))
        for tr in tracks:
            ok = np.all(np.isfinite(tr.position_ned_m)) and np.all(np.isfinite(tr.velocity_ned_m_s))
            self.bad_tracks += 0 if ok else 1
        return super().replan(state, tracks, now_s)


def _totals(link, runner) -> dict[str, int]:
    dec, trk = runner.decoder, runner.tracker
    return {
        "link_in": link.counters["rx"] + sum(link.counters[k] for k in DROP_COUNTERS),
        "rx": link.counters["rx"],
        "decoded": dec.accepted.total() + dec.counters.total() + dec.rejected.total(),
        "adsb": dec.accepted["ADSB_VEHICLE"],
        "adsb_judged": trk.counters["accepted"]
        + sum(trk.rejected.values())
        + runner.counters["adsb_before_origin"],
        "replan_errors": runner.counters["replan_errors"],
    }


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(fuzz_batch(), st.integers(1, 8))
def test_fuzzed_messages_are_taken_or_counted_and_never_raise(batch, per_step):
    planner = CheckingPlanner()
    clock, link, vehicle, runner = setup(mode=15, planner=planner, worker=InlineWorker())
    port = vehicle.port
    vehicle.traffic.clear()
    before = _totals(link, runner)
    for i in range(0, len(batch), per_step):
        for msg, src, comp in batch[i : i + per_step]:
            port.inbox += _pack(msg, src, comp)
        clock.advance(0.05)
        runner.step()  # the fuzzed GLOBAL_POSITION_INTs run the loops
        port.sent.clear()
    after = _totals(link, runner)
    delta = {k: after[k] - before[k] for k in after}
    assert delta["link_in"] == len(batch)
    assert delta["decoded"] == delta["rx"]  # every message the link took was decoded
    assert delta["adsb"] == delta["adsb_judged"]
    assert delta["replan_errors"] == 0
    assert planner.bad_tracks == 0
    assert planner.max_tracks_seen <= TrackerConfig().max_planner_tracks
    assert len(runner.tracker) <= TrackerConfig().max_tracks


# -- the framer ------------------------------------------------------------------------------


def _connected_link():
    port = MemoryPort()
    clock = [0.0]
    link = Link(lambda: port, clock=lambda: clock[0], wall_clock=lambda: clock[0])
    hb = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 10, 4, 3
    )
    port.inbox += _pack(hb, 1, 1)
    link.poll()
    assert link.connected
    return port, link


def _accounted(link) -> int:
    return link.counters["rx"] + sum(link.counters[k] for k in DROP_COUNTERS)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=600), min_size=1, max_size=8))
def test_random_bytes_through_the_framer_never_raise_and_drops_are_counted(chunks):
    port, link = _connected_link()
    reference = mavlink.MAVLink(None, 255, 0)
    reference.robust_parsing = True
    expected = 0
    base = _accounted(link)
    for chunk in chunks:
        port.inbox += chunk
        link.poll()
        expected += len(reference.parse_buffer(chunk) or [])
    # everything the framer produced (frames and BAD_DATA alike) was taken or counted
    assert _accounted(link) - base == expected


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=1, max_size=400), st.integers(1, 5))
def test_frames_after_garbage_without_a_start_marker_are_all_recovered(garbage, n):
    port, link = _connected_link()
    garbage = bytes(b for b in garbage if b not in (0xFD, 0xFE))  # no MAVLink start byte
    status = mavlink.MAVLink_statustext_message(6, b"after garbage")
    frames = b"".join(_pack(status, 1, 1) for _ in range(n))
    rx = link.counters["rx"]
    port.inbox += garbage + frames
    link.poll()
    assert link.counters["rx"] - rx == n
    assert garbage == b"" or link.counters["bad_data"] >= 1
