"""Flight tests: real `swerve sitl` and `swerve fly` processes over loopback UDP (free ports,
cleaned up by PID), scored from the SITL's truth log and the companion's tlog."""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pytest
from pymavlink import mavutil

from companion.logs import read_tlog
from mission.scoring import score
from mission.truth import read_truth_log
from tests.flight.fly_harness import (
    Flight,
    UdpRelay,
    setpoint_vehicle_times,
    sim_time_s,
    wait_for,
)

pytestmark = [pytest.mark.flight, pytest.mark.slow]

SPEEDUP = 10.0

FOUR_WAYPOINTS = """\
version: 1
name: four-waypoints
origin: {lat_deg: -19.87, lon_deg: -43.96, alt_amsl_m: 850}
aircraft: {model: J3Cub, airspeed_m_s: 23, min_turn_radius_m: 100, safe_radius_m: 50}
altitude_m: 120
mission:
  - {north_m: 0, east_m: 0, yaw_deg: 0}
  - {north_m: 900, east_m: 0}
  - {north_m: 1500, east_m: 700}
  - {north_m: 900, east_m: 1400}
  - {north_m: 300, east_m: 900}
no_fly_zones: []
traffic: []
sensing: {range_m: 1500, adsb_rate_hz: 2}
wind: {north_m_s: 0, east_m_s: 0}
duration_s: 300
"""


def planner_records(flight):
    lines = (flight.dir / "planner.jsonl").read_text().splitlines()
    return [json.loads(x) for x in lines if x.strip()]


def mode_events(log):
    return [(e["t_s"], e["mode"]) for e in log.events if e.get("what") == "mode_change"]


def test_takes_over_flies_a_downloaded_4_waypoint_mission_and_hands_back(tmp_path):
    scenario = tmp_path / "four.yaml"
    scenario.write_text(FOUR_WAYPOINTS)
    with Flight(tmp_path / "run", str(scenario), speedup=SPEEDUP) as f:
        # the aircraft circles its start point (LOITER) while the companion downloads the
        # mission and computes the initial paths, then is taken over in GUIDED
        f.start_sitl(duration_s=600, mode="LOITER")
        f.start_fly("--scenario", str(scenario), "--takeover", "--on-complete", "loiter")
        rc = f.wait_fly(240)
        f.stop(f.sitl)
        fly_err = f.stderr("fly")
    assert rc == 0, fly_err[-2000:]
    assert "mission from vehicle: 4 waypoints" in fly_err
    log = read_truth_log(f.truth)
    events = mode_events(log)
    modes = [m for _, m in events]
    assert modes[:3] == ["LOITER", "GUIDED", "LOITER"], modes
    t_guided, t_loiter = events[1][0], events[2][0]
    summary = score(log, planner_records=planner_records(f))
    assert summary["waypoints_total"] == 4
    assert summary["waypoints_reached"] == 4 and summary["mission_complete"], summary
    wp = np.array([[900, 0], [1500, 700], [900, 1400], [300, 900]], dtype=float)
    in_guided = log.own_ned[(log.t_s > t_guided) & (log.t_s < t_loiter), :2]
    closest = np.min(np.hypot(*(in_guided[:, None, :] - wp[None]).transpose(2, 0, 1)), axis=0)
    assert np.all(closest <= 50.0), closest  # every waypoint flown through while in GUIDED
    sp = setpoint_vehicle_times(f.tlog)
    assert sp.min() >= t_guided - 0.5 and sp.max() <= t_loiter + 0.5
    assert np.diff(sp).max() <= 0.5, np.diff(sp).max()
    print(f"4-wp: max setpoint gap {np.diff(sp).max():.3f} s over {len(sp)} setpoints")


@pytest.mark.parametrize("scheme", ["reposition", "course"])
def test_head_on_intruder_keeps_separation(tmp_path, scheme):
    with Flight(tmp_path, "head-on", speedup=SPEEDUP) as f:
        f.start_sitl(duration_s=250)
        f.start_fly("--scenario", "head-on", "--takeover", "--setpoint", scheme)
        rc = f.wait_fly(200)
        f.stop(f.sitl)
    assert rc == 0, f.stderr("fly")[-2000:]
    summary = score(f.truth, planner_records=planner_records(f))
    print(
        f"head-on ({scheme}):",
        {k: summary[k] for k in ("min_separation_m", "losses_of_separation")},
    )
    assert summary["losses_of_separation"] == 0
    assert summary["min_separation_m"] >= summary["safe_radius_m"]
    assert summary["mission_complete"]


def test_gcs_mode_change_stops_setpoints_and_guided_resumes_them(tmp_path):
    with Flight(tmp_path, "empty-leg", speedup=SPEEDUP, gcs=True) as f:
        f.start_sitl(duration_s=900)
        f.start_fly("--scenario", "empty-leg", "--takeover")
        gcs = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{f.gcs_port}", source_system=255, source_component=190
        )
        try:

            def set_mode(mode):
                for _ in range(3):  # UDP: say it thrice
                    gcs.mav.heartbeat_send(6, 8, 0, 0, 0)
                    gcs.mav.command_long_send(1, 1, 176, 0, 1, mode, 0, 0, 0, 0, 0)

            gcs.mav.heartbeat_send(6, 8, 0, 0, 0)
            assert wait_for(
                lambda: f.tlog.exists() and len(setpoint_vehicle_times(f.tlog)) > 25, 90
            )
            set_mode(12)  # LOITER, by another client
            t_off = sim_time_s(f.truth)
            assert wait_for(lambda: sim_time_s(f.truth) > t_off + 10.0, 60)
            set_mode(15)  # back to GUIDED
            t_on = sim_time_s(f.truth)
            assert wait_for(lambda: sim_time_s(f.truth) > t_on + 10.0, 60)
        finally:
            gcs.close()
        f.stop(f.fly)  # SIGTERM: logs flushed and complete
        assert f.fly.returncode == 0, f.stderr("fly")[-2000:]
        f.stop(f.sitl)
    last = planner_records(f)[-1]
    assert last["event"] == "exit" and last["signal"] == signal.SIGTERM
    log = read_truth_log(f.truth)
    events = mode_events(log)
    off = next(t for t, m in events if m == "LOITER")
    on = next(t for t, m in events if m == "GUIDED" and t > off)
    sp = setpoint_vehicle_times(f.tlog)
    before = sp[sp <= off]
    during = sp[(sp > off) & (sp < on)]
    after = sp[sp >= on]
    last_stop = (during.max() if during.size else before.max()) - off
    print(
        f"mode change: last setpoint {last_stop:+.3f} s after LOITER, "
        f"first after GUIDED {after.min() - on:.3f} s"
    )
    assert during.size == 0 or during.max() - off <= 0.5
    assert after.size > 20 and after.min() - on <= 1.0
    assert not any(m == "GUIDED" for t, m in events if off < t < on)  # never re-grabbed


def test_killed_companion_leaves_the_aircraft_loitering(tmp_path):
    # free-running: in lockstep vehicle time stops with the companion, by design
    with Flight(tmp_path, "empty-leg", speedup=SPEEDUP, lockstep=False) as f:
        f.start_sitl(duration_s=900)
        f.start_fly("--scenario", "empty-leg", "--takeover")
        assert wait_for(lambda: f.tlog.exists() and len(setpoint_vehicle_times(f.tlog)) > 50, 90)
        f.stop(f.fly, signal.SIGKILL)
        t_kill = sim_time_s(f.truth)
        assert wait_for(lambda: sim_time_s(f.truth) > t_kill + 90.0, 120)
        f.stop(f.sitl)
    log = read_truth_log(f.truth)
    assert all(m == "GUIDED" for t, m in zip(log.t_s, log.modes, strict=True) if t > t_kill)
    late = log.own_ned[log.t_s > t_kill + 45.0, :2]
    centre = late.mean(axis=0)
    radius = np.hypot(*(late - centre).T)
    print(f"after kill: circling, radius {radius.mean():.0f} m (+-{radius.std():.0f})")
    assert radius.max() < 150.0  # circling a point, not flying a straight line
    at_kill = log.own_ned[np.searchsorted(log.t_s, t_kill), :2]
    assert np.hypot(*(centre - at_kill)) < 600.0  # near where the companion left it
    assert centre[1] == pytest.approx(0.0, abs=150.0)  # on the mission's leg (east 0)


def test_setpoint_stream_has_no_gap_over_half_a_second_in_a_crowded_flight(tmp_path):
    started = time.monotonic()
    # the first 160 s hold the encounters (head-on, crossings, the zones of legs 1 and 2)
    # THE free-running flight test: the real-time path (wall-clock pacing, the planner's
    # deadline, replans racing the setpoint loop) must keep its setpoint stream on its own
    with Flight(tmp_path, "crowded", speedup=5.0, lockstep=False) as f:
        f.start_sitl(duration_s=160)
        # a small offline budget so the companion is flying before the first encounters
        f.start_fly("--scenario", "crowded", "--takeover", "--offline-evals", "5000")
        f.sitl.wait(150)  # the SITL ends at its duration; the companion is then stopped
        rc = f.wait_fly(1)
        f.stop(f.fly)
    sp = setpoint_vehicle_times(f.tlog)
    assert sp.size > 400, f.stderr("fly")[-2000:]
    gaps = np.diff(sp)
    records = planner_records(f)
    lat = [r["latency_ms"] for r in records if "latency_ms" in r]
    print(
        f"crowded: {sp.size} setpoints, max gap {gaps.max():.3f} s, replans {len(lat)}, "
        f"latency p50 {np.percentile(lat, 50):.1f} ms p99 {np.percentile(lat, 99):.1f} ms, "
        f"rc {rc}, wall {time.monotonic() - started:.0f} s"
    )
    assert gaps.max() <= 0.5


def test_link_blackout_is_survived_streams_rerequested_and_setpoints_resume(tmp_path):
    with Flight(tmp_path, "empty-leg", speedup=SPEEDUP) as f:
        relay = UdpRelay(f.port)  # companion <-> relay <-> SITL, over loopback UDP
        try:
            f.start_sitl(duration_s=900)
            f.start_fly("--scenario", "empty-leg", "--takeover", port=relay.port)
            assert wait_for(
                lambda: f.tlog.exists() and len(setpoint_vehicle_times(f.tlog)) > 30, 90
            )
            relay.blocked = True
            t_off = sim_time_s(f.truth)
            time.sleep(5.0)  # wall seconds: more than the companion's 3 s heartbeat-loss limit
            t_on = sim_time_s(f.truth)
            relay.blocked = False
            # wait for what is asserted below: more than 30 setpoints stamped after t_on
            # (setpoints logged during the blackout count in the tlog, not after it)
            assert wait_for(lambda: (setpoint_vehicle_times(f.tlog) > t_on).sum() > 30, 60)
            f.stop(f.fly)
            f.stop(f.sitl)
        finally:
            relay.close()
    assert relay.dropped > 0
    link = planner_records(f)[-1]["link"]
    assert link["link_lost"] == 1 and link["reconnects"] == 1, link
    sp = setpoint_vehicle_times(f.tlog)
    after = sp[sp > t_on]
    assert after.size > 30 and after.min() - t_on < 2.0  # streaming again at once
    log = read_truth_log(f.truth)
    assert all(m == "GUIDED" for t, m in zip(log.t_s, log.modes, strict=True) if t > t_off)
    intervals = [
        m for _, m in read_tlog(f.tlog) if m.get_type() == "COMMAND_LONG" and m.command == 511
    ]
    assert len(intervals) >= 10  # the stream requests went out again after the blackout
    print(f"blackout {t_on - t_off:.1f} s sim: setpoints again {after.min() - t_on:.2f} s after")
