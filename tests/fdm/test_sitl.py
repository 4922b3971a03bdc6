"""swerve sitl as a real process on loopback (pymavlink client, real sockets, real JSBSim), plus
the runner's pacing and truth log in-process with an injected clock."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from fdm.params import ParamStore
from mission.frames import geodetic_to_ned
from mission.scenario import load_builtin
from mission.transfer.driver import MissionTransfer, open_connection, send_gcs_heartbeat
from mission.truth import read_truth_log
from tests.fdm import sitl_proc

pytestmark = pytest.mark.flight


def _connect(port: int):
    conn = open_connection(f"udpin:127.0.0.1:{port}")
    return conn


def _heartbeat(conn, clock, sim_timeout_s=10.0):
    return sitl_proc.recv_until(
        conn, lambda m: m.get_type() == "HEARTBEAT" and m.type == M.MAV_TYPE_FIXED_WING, clock,
        sim_timeout_s,
    )  # fmt: skip


def _ack(conn, clock, command, sim_timeout_s=10.0):
    return sitl_proc.recv_until(
        conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, clock, sim_timeout_s
    )


def test_bad_scenario_exits_2_naming_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = load_builtin("empty-leg").path
    bad.write_text(Path(text).read_text().replace("adsb_rate_hz: 2", "adsb_rate_hz: fast"))
    run = subprocess.run(
        [sys.executable, "-m", "companion", "sitl", str(bad), "--duration", "1"],
        capture_output=True, text=True, timeout=120, cwd=sitl_proc.REPO,
    )  # fmt: skip
    assert run.returncode == 2
    assert "sensing.adsb_rate_hz" in run.stderr and "bad.yaml" in run.stderr
    for args in (["no-such-scenario"], ["empty-leg", "--mavlink", "serial:/dev/x:1"]):
        run = subprocess.run(
            [sys.executable, "-m", "companion", "sitl", *args],
            capture_output=True, text=True, timeout=120, cwd=sitl_proc.REPO,
        )  # fmt: skip
        assert run.returncode == 2, run.stderr


def test_arduplane_telemetry_mission_and_traffic_on_two_endpoints():
    port = sitl_proc.free_udp_port()
    conn = _connect(port)
    args = ["head-on", "--speedup", "20", "--mavlink", f"udpout:127.0.0.1:{port}"]
    with sitl_proc.SitlProcess(*args, "--mavlink", "tcpin:127.0.0.1:0") as sitl:
        clock = sitl_proc.SimClock()
        hb = _heartbeat(conn, clock)
        assert hb is not None, sitl.stderr()
        assert (hb.type, hb.autopilot, hb.custom_mode) == (1, 3, 10)  # fixed wing, APM, AUTO
        flags = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_SAFETY_ARMED
        assert hb.base_mode & flags == flags
        # streams at their default rates, counted in sim time
        counts: dict[str, int] = {}
        t0 = None

        def count(m):
            nonlocal t0
            if m.get_type() == "GLOBAL_POSITION_INT" and t0 is None:
                t0 = m.time_boot_ms / 1000.0
            if t0 is not None:
                counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
            return t0 is not None and clock.t_s - t0 >= 5.0

        assert sitl_proc.recv_until(conn, count, clock, 30.0) is not None
        assert counts["GLOBAL_POSITION_INT"] >= 50  # >= 10 Hz over 5 s of sim time
        assert counts["ATTITUDE"] >= 50
        for name in ("VFR_HUD", "SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT", "HEARTBEAT"):
            assert counts.get(name, 0) >= 4, (name, counts)
        # the head-on intruder as ADS-B: 3120 m ahead, 1500 m range, closing at 48 m/s ->
        # reported from t ~ 34 s
        adsb = sitl_proc.recv_until(conn, lambda m: m.get_type() == "ADSB_VEHICLE", clock, 60.0)
        assert adsb is not None
        assert adsb.ICAO_address == 0xA00001 and adsb.callsign == "HEAD1"
        assert adsb.hor_velocity == 2500 and adsb.heading == 18000
        # the scenario mission is the vehicle's mission, seq 0 home
        send_gcs_heartbeat(conn)
        transfer = MissionTransfer(conn, 1, 1, time.monotonic)
        mission = transfer.download()
        assert len(mission) == 2
        home, wp = mission.items
        assert home.z == pytest.approx(850.0)
        n, e, _ = geodetic_to_ned(wp.lat_deg, wp.lon_deg, 850.0, load_builtin("head-on").origin)
        assert (float(n), float(e)) == pytest.approx((3000.0, 0.0), abs=0.1)
        # the TCP endpoint serves the same vehicle at the same time
        from mission.transfer.driver import open_connection as oc

        tcp = oc(f"tcp:127.0.0.1:{sitl.port('tcpin')}")
        try:
            tclock = sitl_proc.SimClock()
            assert _heartbeat(tcp, tclock) is not None
            tcp.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
            ack = _ack(tcp, tclock, M.MAV_CMD_REQUEST_MESSAGE)
            assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        finally:
            tcp.close()
        assert sitl.stop() == 0
    conn.close()


def test_guided_reposition_loiters_and_truth_log_survives_sigterm(tmp_path):
    truth_path = tmp_path / "truth.jsonl"
    port = sitl_proc.free_udp_port()
    conn = _connect(port)
    scenario = load_builtin("empty-leg")
    args = ["empty-leg", "--speedup", "40", "--mavlink", f"udpout:127.0.0.1:{port}"]
    with sitl_proc.SitlProcess(*args, "--truth", str(truth_path)) as sitl:
        clock = sitl_proc.SimClock()
        assert _heartbeat(conn, clock) is not None, sitl.stderr()
        from mission.frames import ned_to_geodetic

        lat, lon, _ = ned_to_geodetic(800.0, 600.0, 0.0, scenario.origin)
        x, y = int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7))
        conn.mav.command_int_send(
            1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
            -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, 0, x, y, 140.0,
        )  # fmt: skip
        ack = _ack(conn, clock, M.MAV_CMD_DO_REPOSITION)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        hb = _heartbeat(conn, clock)
        assert hb.custom_mode == 15  # GUIDED
        start = clock.t_s
        assert sitl_proc.recv_until(conn, lambda m: False, clock, 200.0) is None
        assert clock.t_s - start >= 199.0
        assert sitl.stop(signal.SIGTERM) == 0
    conn.close()
    log = read_truth_log(truth_path)
    assert log.truncated_lines == 0
    assert any(e["what"] == "mode_change" and e.get("mode") == "GUIDED" for e in log.events)
    t = log.t_s
    assert t[-1] >= 200.0
    assert (len(t) - 1) / (t[-1] - t[0]) >= 9.9  # >= 10 Hz
    late = t > t[-1] - 60.0
    modes = [m for m, keep in zip(log.modes, late, strict=True) if keep]
    assert set(modes) == {"GUIDED"}
    ne = log.own_ned[late, :2]
    radius = ((ne[:, 0] - 800.0) ** 2 + (ne[:, 1] - 600.0) ** 2) ** 0.5
    loiter_rad = ParamStore().get("WP_LOITER_RAD")  # the default, ArduPlane's 60 m
    assert abs(radius.mean() - loiter_rad) < 0.1 * loiter_rad, radius
    alt = -log.own_ned[late, 2]
    assert abs(alt.mean() - 140.0) < 10.0


def test_guided_change_heading_reaches_the_course():
    port = sitl_proc.free_udp_port()
    conn = _connect(port)
    args = ["empty-leg", "--speedup", "40", "--mode", "GUIDED"]
    with sitl_proc.SitlProcess(*args, "--mavlink", f"udpout:127.0.0.1:{port}") as sitl:
        clock = sitl_proc.SimClock()
        assert _heartbeat(conn, clock) is not None, sitl.stderr()
        conn.mav.command_int_send(
            1, 1, 0, M.MAV_CMD_GUIDED_CHANGE_HEADING, 0, 0, 0, 135.0, 5.0, 0, 0, 0, 0.0
        )
        ack = _ack(conn, clock, M.MAV_CMD_GUIDED_CHANGE_HEADING)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        assert sitl_proc.recv_until(conn, lambda m: False, clock, 60.0) is None
        cogs = []

        def sample(m):
            if m.get_type() == "GPS_RAW_INT":
                cogs.append(m.cog / 100.0)
            return len(cogs) >= 20

        assert sitl_proc.recv_until(conn, sample, clock, 30.0) is not None
        assert max(abs((c - 135.0 + 180) % 360 - 180) for c in cogs) < 5.0, cogs
        sitl.stop()
    conn.close()


# ---------------------------------------------------------------- in-process runner


class FakeWall:
    def __init__(self) -> None:
        self.now = 100.0
        self.slept = 0.0

    def clock(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.slept += s
        self.now += s


def test_pacing_runs_sim_time_at_speedup_times_the_injected_clock():
    from fdm.sim import Sitl

    sitl = Sitl(load_builtin("empty-leg"))
    wall = FakeWall()
    sitl.run(duration_s=10.0, speedup=5.0, clock=wall.clock, sleep=wall.sleep)
    assert sitl.state.t_s == pytest.approx(10.0, abs=1 / 60)
    assert wall.now - 100.0 == pytest.approx(2.0, abs=0.01)  # compute took no fake time
    fast = FakeWall()
    sitl.run(duration_s=2.0, speedup=0.0, clock=fast.clock, sleep=fast.sleep)
    assert fast.slept == 0.0
    stop_after = {"n": 0}

    def should_stop():
        stop_after["n"] += 1
        return stop_after["n"] > 30

    before = sitl.state.t_s
    sitl.run(speedup=0.0, should_stop=should_stop)
    assert sitl.state.t_s - before == pytest.approx(30 / 60.0, abs=1e-6)


def test_truth_log_rate_intruders_and_events_in_process(tmp_path):
    from fdm.sim import Sitl
    from mission.truth import TruthLogWriter, header_from_scenario

    scenario = load_builtin("head-on")
    path = tmp_path / "t.jsonl"
    truth = TruthLogWriter(path, header_from_scenario(scenario, 10.0))
    sitl = Sitl(scenario, truth=truth)
    sitl.run_for(20.0)
    sitl.close()
    log = read_truth_log(path)
    assert len(log.t_s) == 201  # t = 0, 0.1, ..., 20.0
    assert log.t_s[1] - log.t_s[0] == pytest.approx(0.1, abs=1e-6)
    assert set(log.modes) == {"AUTO"}
    track = log.intruders[0xA00001]
    assert track.ned_m[-1, 0] == pytest.approx(3120.0 - 25.0 * 20.0, abs=0.01)
    assert math.isclose(float(log.own_ned[-1, 0]), 23.0 * 20.0, rel_tol=0.05)


def test_do_set_home_moves_home_in_the_mission_and_rtl():
    from fdm.endpoint import MavlinkFramer
    from fdm.sim import Sitl

    sitl = Sitl(load_builtin("empty-leg"))
    sitl.run_for(5.0)
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    msg = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_HOME, 0, 1, 0, 0, 0, 0, 0, 0)
    (wire,) = MavlinkFramer().feed(msg.pack(mav))
    (ack,) = sitl.commands.handle(wire, sitl.state.t_s)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    home = sitl.mission_server.mission().items[0]
    assert home.lat_deg == pytest.approx(sitl.autopilot.home.lat_deg, abs=1e-7)
    assert sitl.autopilot.home.north_m == pytest.approx(sitl.state.north_m, abs=30.0)
    assert sitl.autopilot.mission_items[0] == home


def test_every_parameter_extreme_is_flyable():
    from fdm.params import DEFAULT_PARAMS
    from fdm.sim import Sitl

    sitl = Sitl(load_builtin("empty-leg"))
    assert sitl.params.get("AIRSPEED_MIN") <= 23.0 <= sitl.params.get("AIRSPEED_MAX")
    for spec in DEFAULT_PARAMS:
        if spec.name == "SYSID_THISMAV":
            continue
        for value in (spec.minimum, spec.maximum, spec.default):
            assert sitl.params.set(spec.name, value), spec.name
            sitl.run_for(0.1)
    assert sitl.handler_errors == 0
    assert abs(sitl.state.altitude_m - 120.0) < 30.0


def test_stream_rates_are_per_link_as_in_ardupilot():
    import socket

    from fdm.endpoint import EndpointSet, MavlinkFramer
    from fdm.sim import Sitl

    eps = EndpointSet.open(["udpin:127.0.0.1:0"])
    vehicle = ("127.0.0.1", int(eps.urls[0].rsplit(":", 1)[1]))
    clients = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(3)]
    sitl = Sitl(load_builtin("empty-leg"), endpoints=eps)
    try:
        mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        for c in clients:
            c.bind(("127.0.0.1", 0))
            c.setblocking(False)
            c.sendto(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav), vehicle)
        gpi = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
        one_hz = M.MAVLink_command_long_message(1, 1, 511, 0, gpi, 1e6, 0, 0, 0, 0, 0)
        clients[0].sendto(one_hz.pack(mav), vehicle)
        two_hz = M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_POSITION, 2, 1)
        clients[1].sendto(two_hz.pack(mav), vehicle)
        time.sleep(0.05)
        sitl.run_for(0.2)  # requests handled
        framers = [MavlinkFramer() for _ in clients]
        for c, f in zip(clients, framers, strict=True):  # drain what came before
            while True:
                try:
                    f.feed(c.recv(65536), end_of_datagram=True)
                except BlockingIOError:
                    break
        counts = [0, 0, 0]
        for _ in range(20):
            sitl.run_for(0.5)
            for i, (c, f) in enumerate(zip(clients, framers, strict=True)):
                while True:
                    try:
                        msgs = f.feed(c.recv(65536), end_of_datagram=True)
                    except BlockingIOError:
                        break
                    counts[i] += sum(m.get_type() == "GLOBAL_POSITION_INT" for m in msgs)
        assert counts[0] == pytest.approx(10, abs=1)
        assert counts[1] == pytest.approx(20, abs=1)
        assert counts[2] == pytest.approx(100, abs=2)  # untouched link: the 10 Hz default
    finally:
        sitl.close()
        for c in clients:
            c.close()


def test_sigint_stops_cleanly_with_a_complete_truth_log(tmp_path):
    truth = tmp_path / "t.jsonl"
    port = sitl_proc.free_udp_port()
    args = ["head-on", "--speedup", "20", "--mavlink", f"udpout:127.0.0.1:{port}"]
    with sitl_proc.SitlProcess(*args, "--truth", str(truth)) as sitl:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and len(truth.read_text().splitlines()) < 50:
            time.sleep(0.05)
        assert sitl.stop(signal.SIGINT) == 0, sitl.stderr()
    log = read_truth_log(truth)
    assert log.truncated_lines == 0 and len(log) >= 49
    assert 0xA00001 in log.intruders


FOUR_WAYPOINTS = """\
version: 1
name: four-waypoints-auto
origin: {lat_deg: -19.87, lon_deg: -43.96, alt_amsl_m: 850}
aircraft: {model: J3Cub, airspeed_m_s: 23, min_turn_radius_m: 100, safe_radius_m: 50}
altitude_m: 120
mission:
  - {north_m: 0, east_m: 0, yaw_deg: 0}
  - {north_m: 900, east_m: 0, acceptance_radius_m: 90}
  - {north_m: 1500, east_m: 700, acceptance_radius_m: 90}
  - {north_m: 900, east_m: 1400, acceptance_radius_m: 90}
  - {north_m: 300, east_m: 900, acceptance_radius_m: 90}
no_fly_zones: []
traffic: []
sensing: {range_m: 1500, adsb_rate_hz: 2}
wind: {north_m_s: 3, east_m_s: -2}
duration_s: 400
"""


def test_auto_mission_passes_every_waypoint_within_wp_radius(tmp_path):
    import numpy as np

    from fdm.sim import Sitl
    from mission.scenario import load_scenario
    from mission.truth import TruthLogWriter, header_from_scenario

    path = tmp_path / "four.yaml"
    path.write_text(FOUR_WAYPOINTS)
    scenario = load_scenario(path)
    truth_path = tmp_path / "t.jsonl"
    sitl = Sitl(scenario, truth=TruthLogWriter(truth_path, header_from_scenario(scenario, 10.0)))
    for _ in range(80):
        sitl.run_for(5.0)
        if sitl.autopilot.mode_name == "RTL":
            break
    sitl.close()
    log = read_truth_log(truth_path)
    reached = [e["seq"] for e in log.events if e["what"] == "wp_reached"]
    assert reached == [1, 2, 3, 4]
    wp = np.array([[w.north_m, w.east_m] for w in scenario.mission[1:]])
    d = np.hypot(*(log.own_ned[:, None, :2] - wp[None]).transpose(2, 0, 1))
    assert np.all(d.min(axis=0) <= 90.0), d.min(axis=0)  # WP_RADIUS
    auto = np.array([m == "AUTO" for m in log.modes])
    level = auto & (np.abs(log.own_att[:, 0]) < np.radians(3.0)) & (log.t_s > 5.0)
    assert level.sum() > 300
    assert np.abs(-log.own_ned[level, 2] - 120.0).max() <= 10.0
    assert np.abs(log.airspeed_m_s[level] - 23.0).max() <= 2.0
