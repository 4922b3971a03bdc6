"""An ADS-B flood through the real in-memory path (link -> decoder -> runner -> tracker):
10,000 ADSB_VEHICLE per second of vehicle time over 500 addresses, some of them also sent by
a second MAVLink component. The tracker holds at most its cap (the nearest), the planner is
given at most its cap, memory stays flat while the flood goes on, and the drops are counted
(in the counters and the planner log)."""

from __future__ import annotations

import json
import math
import tracemalloc

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.logs import PlannerLog
from companion.tracker import TrackerConfig
from mission.frames import GeoOrigin, ned_to_geodetic
from tests.companion.test_fly_runner import InlineWorker, setup
from tests.companion.test_fuzz import CheckingPlanner

ADDRESSES = 500
PER_SECOND = 10_000
SPOOFED = 20  # addresses also sent by a second component, elsewhere
HOME = GeoOrigin(-19.87, -43.96, 850.0)  # the fake vehicle's home (its origin here)


class Flood:
    """500 intruders flying straight at 30 m/s from 300 m to 20 km out, reported round-robin
    with the vehicle's system id from component 1 (as the autopilot forwards ADS-B) and, for
    the first :data:`SPOOFED` addresses, from component 156 at a position 5 km off."""

    def __init__(self):
        rng = np.random.default_rng(7)
        self.r0 = np.geomspace(300.0, 20_000.0, ADDRESSES)
        bearing = rng.uniform(0.0, 2 * math.pi, ADDRESSES)
        self.p0 = np.column_stack([self.r0 * np.cos(bearing), self.r0 * np.sin(bearing)])
        course = rng.uniform(0.0, 2 * math.pi, ADDRESSES)
        self.course = course
        self.v = 30.0 * np.column_stack([np.cos(course), np.sin(course)])
        self.mav = {c: mavlink.MAVLink(None, 1, c) for c in (1, 156)}
        self.next = 0

    def burst(self, t_s: float, n: int) -> bytes:
        k = (self.next + np.arange(n)) % (ADDRESSES + SPOOFED)
        self.next += n
        spoofed = k >= ADDRESSES
        i = k % ADDRESSES
        p = self.p0[i] + self.v[i] * t_s + np.where(spoofed, 5000.0, 0.0)[:, None]
        lat, lon, alt = ned_to_geodetic(p[:, 0], p[:, 1], np.full(n, -120.0), HOME)
        heading = np.round(np.degrees(self.course[i]) * 100).astype(int) % 36000
        out = []
        for j in range(n):
            msg = mavlink.MAVLink_adsb_vehicle_message(
                0xC00000 + int(i[j]),
                int(round(lat[j] * 1e7)),
                int(round(lon[j] * 1e7)),
                1,
                int(round(alt[j] * 1000)),
                int(heading[j]),
                3000,
                0,
                b"FLOOD",
                1,
                0,
                0x1FF,
                1200,
            )
            out.append(msg.pack(self.mav[156 if spoofed[j] else 1]))
        return b"".join(out)

    def nearest(self, t_s: float, own_ne, count: int) -> set[int]:
        """The ``count`` addresses nearest to ``own_ne`` at flood time ``t_s``."""
        d = np.hypot(*(self.p0 + self.v * t_s - np.asarray(own_ne)).T)
        return set(np.argsort(d)[:count].tolist())


def test_flood_keeps_the_tracker_and_the_planner_input_capped_and_memory_flat(tmp_path):
    planner = CheckingPlanner()
    clock, link, vehicle, runner = setup(mode=15, planner=planner, worker=InlineWorker())
    runner.planner_log = PlannerLog(tmp_path / "planner.jsonl")
    flood = Flood()
    per_step = PER_SECOND // 40  # 25 ms vehicle steps
    t0 = vehicle.t_ms * 1e-3

    def fly_flooded(seconds: float, per_step: int = per_step) -> None:
        for _ in range(int(round(seconds * 40))):
            if per_step:
                vehicle.traffic.append(flood.burst(vehicle.t_ms * 1e-3 - t0, per_step))
            vehicle.step_ms()
            clock.advance(0.025)
            runner.step()

    cap = TrackerConfig()
    fly_flooded(1.0)  # 10,000 reports in the first second
    assert len(runner.tracker) == cap.max_tracks
    tracemalloc.start()  # (slow: traced seconds are short)
    fly_flooded(0.25)
    first, _ = tracemalloc.get_traced_memory()
    fly_flooded(0.5)  # 5,000 more reports
    second, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    fly_flooded(0.1, per_step=0)  # the vehicle sends what it holds with its next position
    runner.planner_log.close()

    trk = runner.tracker
    assert flood.next >= 1.75 * PER_SECOND
    assert len(trk) == cap.max_tracks
    # a report kept would cost > 1 kB: 5,000 more must leave memory flat
    assert second - first < 200_000, second - first
    # the nearest are the ones held (within the slack of the cached farthest distance)
    held = {t.icao - 0xC00000 for t in trk.tracks(runner.now_s)}
    state, t_flood = runner.state, runner.now_s - t0
    own = (state.north_m, state.east_m)
    assert flood.nearest(t_flood, own, 56) <= held <= flood.nearest(t_flood, own, 72)
    assert planner.max_tracks_seen == cap.max_planner_tracks and planner.bad_tracks == 0
    assert trk.counters["capacity"] > 0 and trk.counters["evicted"] > 0
    assert trk.counters["capped"] > 0
    assert trk.counters["source_conflict"] > 0  # the spoofed copies never moved a track
    assert runner.counters["replan_errors"] == 0
    # every report is accounted for
    decoded = runner.decoder.accepted["ADSB_VEHICLE"]
    judged = trk.counters["accepted"] + sum(trk.rejected.values())
    assert decoded == judged + runner.counters["adsb_before_origin"] == flood.next
    # the planner log says so while it happens
    records = [json.loads(x) for x in (tmp_path / "planner.jsonl").read_text().splitlines()]
    drops = [r for r in records if r.get("event") == "input_dropped"]
    assert drops and all(r["tracks"] == cap.max_tracks for r in drops)
    caps = [r["traffic_rejected"]["capacity"] for r in drops]
    assert 0 < caps[0] and caps == sorted(caps) and caps[-1] <= trk.counters["capacity"]
