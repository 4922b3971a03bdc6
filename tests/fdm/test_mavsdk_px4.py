"""MAVSDK, the PX4-native client, against ``swerve sitl --autopilot px4`` (native 4.x binding,
asyncio API), real sockets and the real JSBSim aircraft.

MAVSDK must see a PX4 fixed-wing; its Mission plugin (not mission_raw: PX4 has no home item)
downloads the scenario's mission, uploads a new one and gets the same items back, and flies
it with progress reported; Action arms (MAVSDK switches a PX4 in MISSION to HOLD first) and
returns to launch; Param reads and writes PX4's parameters (bytewise ints); Offboard starts
once a global position setpoint streams and steers the aircraft to it; telemetry names every
mode it passes (MISSION, HOLD, OFFBOARD, RETURN_TO_LAUNCH). What the vehicle did is checked on
the truth log.

MAVSDK streams offboard setpoints at 20 Hz of wall time, 0.6 s of vehicle time at the
speedup used here, so COM_OF_LOSS_T is raised to 3 s; PX4 wants the stream for >= 1 s of
vehicle time before the switch, so the test waits for it before Offboard.start.
"""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import Autopilot, Vehicle  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.info import InfoAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission import MissionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.offboard import PositionGlobalYaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402

from mission.frames import geodetic_to_ned, ned_to_geodetic  # noqa: E402
from mission.scenario import load_builtin  # noqa: E402
from mission.truth import read_truth_log  # noqa: E402
from tests.fdm import sitl_proc  # noqa: E402
from tests.fdm.mavsdk_client import first, ground_station  # noqa: E402

pytestmark = pytest.mark.flight

SCENARIO = load_builtin("empty-leg")
ORIGIN = SCENARIO.origin
SPEEDUP = 12.0
SQUARE_NE = ((600.0, 0.0), (600.0, 600.0), (0.0, 600.0))
OFFBOARD_NE = (-600.0, 900.0)
HOME_NE = (SCENARIO.mission[0].north_m, SCENARIO.mission[0].east_m)


def _ll(north: float, east: float) -> tuple[float, float]:
    lat, lon, _ = ned_to_geodetic(north, east, 0.0, ORIGIN)
    return float(lat), float(lon)


def _ne(pos) -> tuple[float, float]:
    n, e, _ = geodetic_to_ned(pos.latitude_deg, pos.longitude_deg, 0.0, ORIGIN)
    return float(n), float(e)


def _first(gen, predicate=lambda _: True, timeout_s=30.0):
    return first(gen, predicate, timeout_s)


def _items() -> list[MissionItem]:
    out = []
    for n, e in SQUARE_NE:
        lat, lon = _ll(n, e)
        out.append(
            MissionItem(
                latitude_deg=lat,
                longitude_deg=lon,
                relative_altitude_m=110.0,
                is_fly_through=True,
                acceptance_radius_m=40.0,
            )
        )
    return out


async def _session(port: int) -> dict:
    out: dict = {"modes": []}
    async with ground_station(port) as system:
        out["autopilot"] = await system.autopilot_type()
        out["vehicle"] = await system.vehicle_type()
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        mission, info, offboard = MissionAsync(system), InfoAsync(system), OffboardAsync(system)
        out["version"] = await info.get_version()
        param = ParamAsync(system)  # PX4's names and bytewise int encoding
        out["COM_OF_LOSS_T"] = await param.get_param_float("COM_OF_LOSS_T")
        out["COM_OBL_RC_ACT"] = await param.get_param_int("COM_OBL_RC_ACT")
        await param.set_param_int("NAV_RCL_ACT", 1)
        out["NAV_RCL_ACT"] = await param.get_param_int("NAV_RCL_ACT")

        async def watch_modes():
            async for mode in telemetry.subscribe_flight_mode():
                if not out["modes"] or out["modes"][-1] != mode:
                    out["modes"].append(mode)

        watcher = asyncio.ensure_future(watch_modes())
        out["mode_start"] = await _first(telemetry.subscribe_flight_mode())
        out["scenario_mission"] = (await mission.download_mission()).mission_items

        await mission.upload_mission(MissionPlan(_items()))
        out["downloaded"] = (await mission.download_mission()).mission_items
        await action.arm()
        out["armed"] = await _first(telemetry.subscribe_armed())
        out["mode_after_arm"] = await _first(
            telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD
        )
        await mission.start_mission()
        await _first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION)
        progress = []
        async for p in mission.subscribe_mission_progress():
            progress.append((p.current, p.total))
            if p.current >= 2:
                break
        out["progress"] = progress

        lat, lon = _ll(*OFFBOARD_NE)
        target = PositionGlobalYaw(lat, lon, 150.0, 0.0, PositionGlobalYaw.AltitudeType.REL_HOME)
        await offboard.set_position_global(target)  # MAVSDK streams it from now on
        await asyncio.sleep(3.0 / SPEEDUP)  # >= 1 s of vehicle time of stream (PX4's rule)
        await offboard.start()
        await _first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD)

        def near_offboard(pos):  # on its loiter circle (NAV_LOITER_RAD 80 m) about the point
            return math.dist(_ne(pos), OFFBOARD_NE) < 120.0

        out["at_offboard"] = await _first(telemetry.subscribe_position(), near_offboard, 60.0)
        await offboard.stop()  # MAVSDK: HOLD, setpoints stop
        await action.return_to_launch()
        await _first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH)

        def near_home(pos):
            return math.dist(_ne(pos), HOME_NE) < 250.0

        out["at_home"] = await _first(telemetry.subscribe_position(), near_home, 60.0)
        watcher.cancel()
    return out


def test_mavsdk_mission_action_offboard_against_px4(tmp_path):
    port = sitl_proc.free_udp_port()
    truth = tmp_path / "truth.jsonl"
    args = ["empty-leg", "--autopilot", "px4", "--speedup", str(SPEEDUP),
            "--mavlink", f"udpout:127.0.0.1:{port}", "--param", "COM_OF_LOSS_T=3",
            "--truth", str(truth)]  # fmt: skip
    with sitl_proc.SitlProcess(*args) as sitl:
        out = asyncio.run(asyncio.wait_for(_session(port), 150.0))
        assert sitl.alive(), sitl.stderr()
        assert sitl.stop() == 0
    assert out["autopilot"] == Autopilot.PX4
    assert out["vehicle"] == Vehicle.FIXED_WING
    assert (out["version"].flight_sw_major, out["version"].flight_sw_minor) == (1, 15)
    assert out["mode_start"] == FlightMode.MISSION
    assert out["COM_OF_LOSS_T"] == pytest.approx(3.0)  # --param COM_OF_LOSS_T=3
    assert out["COM_OBL_RC_ACT"] == 0 and out["NAV_RCL_ACT"] == 1

    # PX4's convention: the scenario's waypoints from seq 0, no home item
    scenario = out["scenario_mission"]
    assert len(scenario) == len(SCENARIO.mission) - 1
    for item, wp in zip(scenario, SCENARIO.mission[1:], strict=True):
        lat, lon = _ll(wp.north_m, wp.east_m)
        assert (item.latitude_deg, item.longitude_deg) == pytest.approx((lat, lon), abs=1e-6)
        assert item.relative_altitude_m == pytest.approx(SCENARIO.altitude_m)
    down = out["downloaded"]
    assert len(down) == len(SQUARE_NE)
    for got, sent in zip(down, _items(), strict=True):
        assert got.latitude_deg == pytest.approx(sent.latitude_deg, abs=1e-7)
        assert got.longitude_deg == pytest.approx(sent.longitude_deg, abs=1e-7)
        assert got.relative_altitude_m == pytest.approx(sent.relative_altitude_m)
        assert got.acceptance_radius_m == pytest.approx(sent.acceptance_radius_m)
        assert got.is_fly_through is True

    assert out["armed"] is True
    assert out["mode_after_arm"] == FlightMode.HOLD
    currents = [c for c, _ in out["progress"]]
    assert currents == sorted(currents) and currents[-1] >= 2
    assert {t for _, t in out["progress"]} == {len(SQUARE_NE)}
    seen = set(out["modes"])
    for mode in (FlightMode.MISSION, FlightMode.HOLD, FlightMode.OFFBOARD):
        assert mode in seen, out["modes"]
    assert FlightMode.RETURN_TO_LAUNCH in seen, out["modes"]

    log = read_truth_log(truth)
    modes = list(log.modes)
    assert {"MISSION", "HOLD", "OFFBOARD", "RTL"} <= set(modes)
    reached = [e["seq"] for e in log.events if e["what"] == "wp_reached"]
    i_upload = modes.index("HOLD")  # the new mission is flown after the arm's HOLD
    later = [e["seq"] for e in log.events
             if e["what"] == "wp_reached" and e["t_s"] >= log.t_s[i_upload]]  # fmt: skip
    assert later[:2] == [0, 1], reached
    # the waypoints were passed: the closest approach to each within its acceptance radius
    mission_idx = [i for i, m in enumerate(modes) if m == "MISSION" and i > i_upload]
    ne = log.own_ned[mission_idx, :2]
    for n, e in SQUARE_NE[:2]:
        assert np.min(np.hypot(ne[:, 0] - n, ne[:, 1] - e)) < 60.0
    # offboard steered it to the setpoint, at the setpoint's altitude (150 m above home)
    off = [i for i, m in enumerate(modes) if m == "OFFBOARD"]
    ne = log.own_ned[off, :2]
    dist = np.hypot(ne[:, 0] - OFFBOARD_NE[0], ne[:, 1] - OFFBOARD_NE[1])
    # (the client saw < 120 m; OFFBOARD went on until its stop arrived, so the truth log has
    # a sample at least that close, give or take one 10 Hz sample's 2.3 m of flight)
    assert dist[-1] < dist[0] - 300.0 and dist.min() < 125.0
    closest = off[int(np.argmin(dist))]
    assert -log.own_ned[closest, 2] == pytest.approx(150.0, abs=20.0)
    # RTL heads home
    rtl = [i for i, m in enumerate(modes) if m == "RTL"]
    ne = log.own_ned[rtl, :2]
    home_dist = np.hypot(ne[:, 0] - HOME_NE[0], ne[:, 1] - HOME_NE[1])
    assert home_dist[-1] < home_dist[0] - 300.0
