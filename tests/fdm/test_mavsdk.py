"""A real, unmodified client: MAVSDK (native 4.x binding, asyncio API) against swerve sitl.

MAVSDK must see an ArduPilot fixed-wing, read its position, upload and download a mission with
mission_raw (seq 0 = home), arm, start the mission and report progress, fly goto_location as a
GUIDED reposition and return to launch. What the vehicle did is checked on the truth log.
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
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402

from mission.frames import geodetic_to_ned, ned_to_geodetic  # noqa: E402
from mission.scenario import load_builtin  # noqa: E402
from mission.truth import read_truth_log  # noqa: E402
from tests.fdm import sitl_proc  # noqa: E402
from tests.fdm.mavsdk_client import first, ground_station  # noqa: E402

pytestmark = pytest.mark.flight

SCENARIO = load_builtin("empty-leg")
ORIGIN = SCENARIO.origin
SQUARE_NE = ((600.0, 0.0), (600.0, 600.0), (0.0, 600.0))
GOTO_NE = (-700.0, -500.0)


def _e7(north: float, east: float) -> tuple[int, int]:
    lat, lon, _ = ned_to_geodetic(north, east, 0.0, ORIGIN)
    return int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7))


async def _scenario(port: int) -> dict:
    out: dict = {}
    async with ground_station(port) as system:
        out["autopilot"] = await system.autopilot_type()
        out["vehicle"] = await system.vehicle_type()
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        mission, info = MissionRawAsync(system), InfoAsync(system)
        out["version"] = await info.get_version()
        out["position"] = await first(telemetry.subscribe_position())
        out["mode_start"] = await first(telemetry.subscribe_flight_mode())

        home = (await mission.download_mission())[0]
        items = [MissionItem(0, 0, 16, 1, 1, 0, 0, 0, 0, home.x, home.y, home.z, 0)]
        for i, (n, e) in enumerate(SQUARE_NE):
            x, y = _e7(n, e)
            items.append(MissionItem(i + 1, 6, 16, 0, 1, 0, 0, 0, math.nan, x, y, 110.0, 0))
        await mission.upload_mission(items)
        out["downloaded"] = await mission.download_mission()
        await action.arm()
        out["armed"] = await first(telemetry.subscribe_armed())
        await mission.start_mission()
        out["mode_mission"] = await first(
            telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION
        )
        progress = []
        async for p in mission.subscribe_mission_progress():
            progress.append((p.current, p.total))
            if p.current >= 3:
                break
        out["progress"] = progress

        lat, lon, _ = ned_to_geodetic(GOTO_NE[0], GOTO_NE[1], 0.0, ORIGIN)
        await action.goto_location(float(lat), float(lon), ORIGIN.alt_amsl_m + 130.0, math.nan)

        def near_goto(pos):
            n, e, _ = geodetic_to_ned(pos.latitude_deg, pos.longitude_deg, 0.0, ORIGIN)
            # well inside the 150 m asserted on the truth log below: the telemetry the client
            # sees and the truth sample nearest it are not the same instant
            return math.hypot(float(n) - GOTO_NE[0], float(e) - GOTO_NE[1]) < 120.0

        out["at_goto"] = await first(telemetry.subscribe_position(), near_goto, 60.0)
        await action.return_to_launch()
        out["mode_rtl"] = await first(
            telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH
        )
    return out


def test_mavsdk_discovers_flies_a_mission_goto_and_rtl(tmp_path):
    port = sitl_proc.free_udp_port()
    truth = tmp_path / "truth.jsonl"
    args = ["empty-leg", "--speedup", "15", "--mavlink", f"udpout:127.0.0.1:{port}"]
    with sitl_proc.SitlProcess(*args, "--truth", str(truth)) as sitl:
        out = asyncio.run(asyncio.wait_for(_scenario(port), 120.0))
        assert sitl.alive(), sitl.stderr()
        assert sitl.stop() == 0
    assert out["autopilot"] == Autopilot.ARDUPILOT
    assert out["vehicle"] == Vehicle.FIXED_WING
    assert (out["version"].flight_sw_major, out["version"].flight_sw_minor) == (4, 5)
    assert out["position"].relative_altitude_m == pytest.approx(SCENARIO.altitude_m, abs=10)
    assert out["mode_start"] == FlightMode.MISSION
    down = out["downloaded"]
    assert [d.seq for d in down] == [0, 1, 2, 3]
    assert down[0].z == pytest.approx(ORIGIN.alt_amsl_m)  # seq 0 is home (AMSL)
    assert [(d.x, d.y) for d in down[1:]] == [_e7(n, e) for n, e in SQUARE_NE]
    assert out["armed"] is True
    currents = [c for c, _ in out["progress"]]
    assert currents == sorted(currents) and currents[-1] >= 3
    assert {t for _, t in out["progress"]} == {4}

    log = read_truth_log(truth)
    # the last mode from the mode-change events (written with the HEARTBEAT that announced
    # it): the next sample may come after the stop
    changes = [e["mode"] for e in log.events if e["what"] == "mode_change"]
    modes = list(log.modes)
    assert "GUIDED" in modes and changes[-1] == "RTL"
    first_guided = modes.index("GUIDED")
    assert "AUTO" in modes[:first_guided]
    reached = [e["seq"] for e in log.events if e["what"] == "wp_reached"]
    assert reached[:2] == [1, 2]
    guided = [i for i, m in enumerate(modes) if m == "GUIDED"]
    # the client commands RTL as soon as its telemetry shows the aircraft within 120 m; at
    # 15x the aircraft flies ~35 m per 0.1 s of wall-clock delay, so the distance is taken at
    # the closest GUIDED sample, not at the last one
    ne = log.own_ned[guided, :2]
    dist = np.hypot(ne[:, 0] - GOTO_NE[0], ne[:, 1] - GOTO_NE[1])
    closest = int(np.argmin(dist))
    assert dist[closest] < 150.0
    assert -log.own_ned[guided[closest], 2] == pytest.approx(130.0, abs=15.0)
