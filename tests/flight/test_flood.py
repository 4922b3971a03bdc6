"""A real-UDP ADS-B flood: `swerve fly` against `swerve sitl` (head-on), with 10,000
ADSB_VEHICLE per wall second over 500 addresses injected into the companion's link for a few
seconds around the encounter — from a second component of the vehicle's system (as a rogue
or broken ADS-B receiver on the vehicle's network would), including copies of the real
intruder's address at a false position. The aircraft keeps flying its mission and keeps
separation, the companion exits cleanly, and its counters show the cap and the drops."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.demo.run import input_counters
from companion.tracker import TrackerConfig
from mission.frames import GeoOrigin, ned_to_geodetic
from mission.scoring import score
from tests.flight.fly_harness import (
    Flight,
    UdpRelay,
    setpoint_vehicle_times,
    sim_time_s,
    wait_for_sim_time,
)

pytestmark = [pytest.mark.flight, pytest.mark.slow]

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)  # head-on's
REAL_ICAO = 0xA00001
RATE = 10_000  # ADSB_VEHICLE per wall second
ADDRESSES = 500
PER_DATAGRAM = 25


class InjectingRelay(UdpRelay):
    """The harness relay, plus :meth:`inject`: datagrams to the companion as if from the SITL."""

    def inject(self, data: bytes) -> bool:
        if self.client is None:
            return False
        self.sock_front.sendto(data, self.client)
        return True


def flood_round() -> list[bytes]:
    """One round (one report per address, plus 20 spoofed copies of the real intruder's
    address) as datagrams of :data:`PER_DATAGRAM` messages, from system 1 component 156.
    Stationary reports: 460 from 2 to 20 km out, 40 at the flight's altitude 1.3 to 1.45 km
    east of the leg (in view, no conflict: more than the planner is given), the copies on the
    leg, where the real intruder is not."""
    mav = mavlink.MAVLink(None, 1, 156)
    rng = np.random.default_rng(11)
    far = rng.uniform(2000.0, 20000.0, ADDRESSES - 40)
    bearing = rng.uniform(0.0, 2 * np.pi, ADDRESSES - 40)
    ne = np.vstack(
        [
            np.column_stack([far * np.cos(bearing), far * np.sin(bearing)]),
            np.column_stack([np.linspace(0.0, 3000.0, 40), rng.uniform(1300.0, 1450.0, 40)]),
        ]
    )
    icaos = [0xD00000 + i for i in range(ADDRESSES)]
    ne = np.vstack([ne, np.tile([[700.0, 0.0]], (20, 1))])
    icaos += [REAL_ICAO] * 20
    lat, lon, alt = ned_to_geodetic(ne[:, 0], ne[:, 1], np.full(len(ne), -120.0), ORIGIN)
    frames = [
        mavlink.MAVLink_adsb_vehicle_message(
            icao,
            int(round(la * 1e7)),
            int(round(lo * 1e7)),
            1,
            int(round(al * 1000)),
            0,
            0,
            0,
            b"FLOOD",
            1,
            0,
            0x1FF & ~mavlink.ADSB_FLAGS_VALID_HEADING,
            1200,
        ).pack(mav)
        for icao, la, lo, al in zip(icaos, lat, lon, alt, strict=True)
    ]
    return [b"".join(frames[i : i + PER_DATAGRAM]) for i in range(0, len(frames), PER_DATAGRAM)]


class Flooder(threading.Thread):
    """Sends :func:`flood_round` at :data:`RATE` messages per second until stopped."""

    def __init__(self, relay: InjectingRelay):
        super().__init__(daemon=True)
        self.relay = relay
        self.datagrams = flood_round()
        self.per_round = ADDRESSES + 20
        self.stop = threading.Event()
        self.sent = 0

    def run(self) -> None:
        period = self.per_round / RATE
        next_t = time.monotonic()
        while not self.stop.is_set():
            for d in self.datagrams:
                if self.relay.inject(d):
                    self.sent += PER_DATAGRAM
            next_t += period
            self.stop.wait(max(0.0, next_t - time.monotonic()))


def test_a_flood_of_adsb_is_capped_counted_and_the_flight_goes_on(tmp_path):
    speedup = 4.0
    with Flight(tmp_path, "head-on", speedup=speedup) as f:
        relay = InjectingRelay(f.port)
        flooder = Flooder(relay)
        try:
            f.start_sitl(duration_s=250)
            f.start_fly("--scenario", "head-on", "--takeover", port=relay.port)
            # the real intruder is reported from ~34 s (1.5 km sensing range): flood from 40 s
            # of vehicle time, through the closest approach (65 s)
            assert wait_for_sim_time(f.truth, 40.0)
            t_from = sim_time_s(f.truth)
            flooder.start()
            # under the flood the 2-core machine's three busy processes (this one sending, the
            # companion decoding, the SITL) share the CPU: the SITL has run at 0.3x real time
            # here and slower on a loaded CI host, so what is waited for is progress (the sim
            # time still advancing), not the 4x asked
            assert wait_for_sim_time(f.truth, 75.0)
            flooder.stop.set()
            flooder.join(5)
            t_to = sim_time_s(f.truth)
            rc = f.wait_fly(200)
            f.stop(f.sitl)
        finally:
            flooder.stop.set()
            relay.close()
    fly_err = f.stderr("fly")
    assert rc == 0, fly_err[-2000:]
    assert "Traceback" not in fly_err
    records = [json.loads(x) for x in (f.dir / "planner.jsonl").read_text().splitlines()]
    exit_record = records[-1]
    assert exit_record["event"] == "exit"
    counts = input_counters(records)
    rejected = counts["traffic_rejected"]
    cap = TrackerConfig()
    assert flooder.sent >= 2 * RATE
    assert rejected["capacity"] > 0 and rejected["source_conflict"] > 0
    assert exit_record["tracker"]["capped"] > 0  # the planner was given its cap, no more
    drops = [r for r in records if r.get("event") == "input_dropped"]
    assert drops and max(r["tracks"] for r in drops) <= cap.max_tracks
    summary = score(f.truth, planner_records=records)
    assert summary["mission_complete"] and summary["losses_of_separation"] == 0, summary
    # the spoofed copies never moved the real intruder's track: the planner kept flying the
    # leg's avoidance of the real one (no loss) and setpoints kept coming through the flood
    sp = setpoint_vehicle_times(f.tlog)
    during = sp[(sp >= t_from) & (sp <= t_to)]
    assert during.size > 0.5 * 5.0 * (t_to - t_from)  # 5 Hz, at least half of them
    lat = [
        r["latency_ms"]
        for r in records
        if "latency_ms" in r and "event" not in r and t_from <= r["t_s"] <= t_to
    ]
    adsb_in = exit_record["decode"]["accepted"].get("ADSB_VEHICLE", 0)
    print(
        f"flood: {flooder.sent} sent over {t_to - t_from:.1f} s vehicle time at {speedup:g}x, "
        f"{adsb_in} ADS-B decoded, rejected {rejected}, "
        f"capped {exit_record['tracker'].get('capped', 0)}, "
        f"max setpoint gap in the flood {np.diff(during).max():.3f} s, "
        f"replans in the flood {len(lat)}: p50 {np.percentile(lat, 50):.1f} ms "
        f"p99 {np.percentile(lat, 99):.1f} ms; min separation {summary['min_separation_m']:.1f} m"
    )
