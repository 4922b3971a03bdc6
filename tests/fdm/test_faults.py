"""fdm.faults: the link impairment queues (seeded, per direction), and the SITL applying a
scenario's vehicle faults in-process (reboot, GPS glitch, ADS-B dropout, blackout) over a real
loopback UDP endpoint."""

from __future__ import annotations

import json
import socket
from collections import Counter

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from fdm.faults import BOOT_SILENCE_S, VehicleFaults, _Queue
from mission.scenario import load_builtin
from mission.scenario_types import (
    AdsbDropout,
    AutopilotReboot,
    FaultsSpec,
    GpsGlitch,
    LinkFaults,
    LinkImpairment,
    TimeWindow,
)


def _drain(q, t_end, step=1 / 60):
    out = []
    t = 0.0
    while t <= t_end:
        out += [(t, item) for item in q.due(t)]
        t += step
    return out


def _feed(spec, seed=3, n=2000, period=0.01):
    counters = Counter()
    q = _Queue(spec, np.random.default_rng(seed), counters, "x_")
    for i in range(n):
        q.put(i * period, (i, i * period))
    return q, counters


def test_loss_delay_and_jitter_keep_order_and_repeat_with_the_seed():
    spec = LinkImpairment(loss=0.2, delay_s=0.15, jitter_s=0.05)
    q, c = _feed(spec)
    got = _drain(q, 30.0)
    ids = [item[0] for _, item in got]
    assert ids == sorted(ids)  # jitter alone never reorders
    assert 0.17 < c["x_lost"] / c["x_sent"] < 0.23
    assert len(got) == c["x_sent"] - c["x_lost"]
    lag = np.array([t - item[1] for t, item in got])
    assert lag.min() >= 0.1 - 1e-9 and lag.max() <= 0.2 + 1 / 60 + 0.01
    assert 0.13 < lag.mean() < 0.19
    again = _drain(_feed(spec)[0], 30.0)
    assert again == got  # same seed, same pattern
    other = _drain(_feed(spec, seed=4)[0], 30.0)
    assert [i for _, (i, _) in other] != ids


def test_duplicates_and_reorders():
    q, c = _feed(LinkImpairment(duplicate=0.1, reorder=0.1))
    ids = [item[0] for _, item in _drain(q, 30.0)]
    assert 0.07 < c["x_duplicated"] / c["x_sent"] < 0.13
    assert 0.07 < c["x_reordered"] / c["x_sent"] < 0.13
    assert len(ids) <= c["x_sent"] + c["x_duplicated"]  # a datagram held at the end waits
    assert len(ids) >= c["x_sent"] + c["x_duplicated"] - 2
    swapped = sum(1 for a, b in zip(ids, ids[1:], strict=False) if b < a)
    assert swapped > 0.05 * len(ids)
    assert Counter(ids).most_common(1)[0][1] == 2  # duplicates delivered twice


def test_no_impairment_is_no_delay():
    q, c = _feed(LinkImpairment(), n=10)
    assert [t for t, _ in _drain(q, 1.0)][:1] == [0.0]
    assert c["x_lost"] == 0


def _client(port):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    sock.sendto(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav), ("127.0.0.1", port))
    return sock


def _receive(sock, framer, sitl, out):
    while True:
        try:
            data = sock.recv(65535)
        except BlockingIOError:
            return
        for msg in framer.feed(data, end_of_datagram=True):
            out.append((sitl.state.t_s, msg))


def test_sitl_applies_reboot_glitch_dropout_and_blackout(tmp_path):
    from dataclasses import replace

    from fdm.endpoint import EndpointSet, MavlinkFramer
    from fdm.sim import Sitl
    from mission.truth import TruthLogWriter, header_from_scenario, read_truth_log

    base = load_builtin("head-on")
    faults = FaultsSpec(
        seed=1,
        link=LinkFaults(blackouts=(TimeWindow(4.0, 1.0),)),
        adsb_dropouts=(AdsbDropout(TimeWindow(0.0, 3.0), 0xA00001),),
        gps_glitch=GpsGlitch(TimeWindow(1.0, 1.0), 0.0, 200.0),
        autopilot_reboot=AutopilotReboot(6.0),
    )
    near = replace(base.traffic[0], start_ned_m=(1000.0, 0.0, -120.0))  # in ADS-B range
    scenario = replace(base, traffic=(near,), faults=faults)
    eps = EndpointSet.open(["udpin:127.0.0.1:0"])
    port = int(eps.urls[0].rsplit(":", 1)[1])
    path = tmp_path / "truth.jsonl"
    sitl = Sitl(scenario, endpoints=eps, truth=TruthLogWriter(path, header_from_scenario(base, 10)))
    sock = _client(port)
    framer = MavlinkFramer()
    got: list = []
    try:
        sitl.run_for(0.1)  # the heartbeat makes the client a target
        truth_en = []
        for _ in range(int(11.0 * 60)):
            sitl.run_for(1 / 60)
            _receive(sock, framer, sitl, got)
            truth_en.append((sitl.state.t_s, sitl.state.east_m))
    finally:
        sitl.close()
        sock.close()
    gpi = [(t, m) for t, m in got if m.get_type() == "GLOBAL_POSITION_INT"]
    times = np.array([t for t, _ in gpi])
    boot = np.array([m.time_boot_ms for _, m in gpi]) * 1e-3
    # blackout 4-5 s and the reboot's silence 6-8 s: nothing received
    for lo, hi in ((4.0 + 0.02, 5.0), (6.0 + 0.02, 6.0 + BOOT_SILENCE_S)):
        assert not any(lo < t < hi for t, _ in got), (lo, hi)
    # time_boot_ms restarts at the reboot
    after = times > 6.0 + BOOT_SILENCE_S - 1e-6
    assert np.all(np.abs(boot[~after] - times[~after]) < 0.02)
    assert np.all(np.abs(boot[after] - (times[after] - 6.0)) < 0.02)
    # the glitch: reported east 200 m off the truth between 1 and 2 s, then back
    origin = base.origin
    from mission.frames import geodetic_to_ned

    east_reported = np.array(
        [geodetic_to_ned(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3, origin)[1] for _, m in gpi]
    )
    truth_t = np.array([t for t, _ in truth_en])
    east_truth = np.interp(times, truth_t, np.array([e for _, e in truth_en]))
    offset = east_reported - east_truth
    inside = (times > 1.05) & (times < 1.95)
    outside = (times < 0.95) | ((times > 2.05) & (times < 4.0))
    assert np.all(np.abs(offset[inside] - 200.0) < 2.0)
    assert np.all(np.abs(offset[outside]) < 2.0)
    # the dropout: no ADSB_VEHICLE before 3 s, reports after it
    adsb = [t for t, m in got if m.get_type() == "ADSB_VEHICLE"]
    assert adsb and min(adsb) >= 3.0
    # the reboot: back in the boot mode (AUTO), armed, the mission kept
    hb = [m for t, m in got if m.get_type() == "HEARTBEAT" and t > 6.0 + BOOT_SILENCE_S]
    assert hb and hb[0].custom_mode == 10 and hb[0].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert len(sitl.autopilot.mission_items) == len(base.mission)
    log = read_truth_log(path)
    faults_seen = [(e["fault"], e["phase"]) for e in log.events if e["what"] == "fault"]
    assert faults_seen == [
        ("adsb_dropout", "start"),
        ("gps_glitch", "start"),
        ("gps_glitch", "end"),
        ("adsb_dropout", "end"),
        ("link_blackout", "start"),
        ("link_blackout", "end"),
        ("autopilot_reboot", "start"),
        ("autopilot_reboot", "end"),
    ]
    counters = [e for e in log.events if e["what"] == "fault_counters"][-1]
    assert counters["blackout_dropped"] > 0 and counters["adsb_hidden"] > 0
    # the truth log shows the aircraft's true path: no 200 m step
    assert np.max(np.abs(np.diff(log.own_ned[:, 1]))) < 5.0
    json.dumps(counters)


def test_vehicle_faults_hide_only_the_named_intruder():
    f = VehicleFaults(
        FaultsSpec(adsb_dropouts=(AdsbDropout(TimeWindow(1.0, 2.0), 7),)),
        load_builtin("head-on").origin,
    )

    class Msg:
        def __init__(self, icao):
            self.ICAO_address = icao

    msgs = [Msg(7), Msg(8)]
    assert [m.ICAO_address for m in f.adsb(0.5, msgs)] == [7, 8]
    assert [m.ICAO_address for m in f.adsb(1.5, msgs)] == [8]
    assert [m.ICAO_address for m in f.adsb(3.0, msgs)] == [7, 8]
    assert f.counters["adsb_hidden"] == 1


@pytest.mark.parametrize("seed", [0, 1])
def test_blackout_and_silence_flags(seed):
    f = VehicleFaults(
        FaultsSpec(seed=seed, link=LinkFaults(blackouts=(TimeWindow(10.0, 3.0),)),
                   autopilot_reboot=AutopilotReboot(20.0)),
        load_builtin("head-on").origin,
    )  # fmt: skip
    assert not f.blackout(9.99) and f.blackout(10.0) and f.blackout(12.99) and not f.blackout(13)
    assert not f.reboot_due(19.9) and f.reboot_due(20.0) and not f.reboot_due(20.1)
    assert f.silent(20.5) and not f.silent(20.0 + BOOT_SILENCE_S)
