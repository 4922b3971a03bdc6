"""Flight plan sources: mission items (frames, skipped items, fence exclusion zones) and
scenarios -> FlightPlan; the mission download over our own link against the mission package's
vehicle-side MissionServer (in-memory link, manual clock)."""

from __future__ import annotations

from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.decode import Decoder, MissionMessage, StateAssembler
from companion.fly.flight_plan import plan_from_mission, plan_from_scenario, with_yaws_from
from companion.link import Link, download
from mission.frames import GeoOrigin, ned_to_geodetic
from mission.items import Mission, MissionItem
from mission.scenario import load_builtin
from mission.transfer import MissionServer
from mission.zones import CircleZone, PolygonZone
from tests.companion.fly_support import Autopilot, ManualClock, MemoryPort

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
C = mavlink


def ll(n, e):
    lat, lon, _ = ned_to_geodetic(n, e, 0.0, ORIGIN)
    return int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7))


def item(
    seq,
    n,
    e,
    z,
    frame=C.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    cmd=C.MAV_CMD_NAV_WAYPOINT,
    mtype=C.MAV_MISSION_TYPE_MISSION,
    **params,
):
    x, y = ll(n, e)
    return MissionItem(
        seq=seq, frame=frame, command=cmd, x=x, y=y, z=z, mission_type=mtype, **params
    )


def mission():
    return Mission(
        (
            item(0, 0, 0, 850.0, frame=C.MAV_FRAME_GLOBAL),  # home
            item(1, 1000, 0, 120.0, param2=30.0, param4=90.0),
            item(2, 1000, 500, 970.0, frame=C.MAV_FRAME_GLOBAL_INT),
            MissionItem(
                seq=3, frame=C.MAV_FRAME_MISSION, command=C.MAV_CMD_DO_CHANGE_SPEED, param2=20.0
            ),
            item(4, 0, 500, 100.0, cmd=C.MAV_CMD_NAV_LOITER_UNLIM),
        )
    )


def fence():
    F = C.MAV_MISSION_TYPE_FENCE
    poly = C.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    incl = C.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    items = [
        item(
            0,
            500,
            200,
            0.0,
            C.MAV_FRAME_GLOBAL,
            C.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            F,
            param1=80.0,
        )
    ]
    for k, (n, e) in enumerate([(100, 100), (100, 300), (300, 300), (300, 100)]):
        items.append(item(1 + k, n, e, 0.0, C.MAV_FRAME_GLOBAL, poly, F, param1=4.0))
    for k, (n, e) in enumerate([(-5000, -5000), (-5000, 5000), (5000, 0)]):
        items.append(item(5 + k, n, e, 0.0, C.MAV_FRAME_GLOBAL, incl, F, param1=3.0))
    return Mission(tuple(items), F)


def test_mission_items_become_waypoints_in_ned_above_origin():
    plan = plan_from_mission(mission(), ORIGIN, home_alt_amsl_m=850.0, fence=fence())
    assert plan.skipped_items == 1  # DO_CHANGE_SPEED
    (a, b, c) = plan.waypoints
    assert (a.north_m, a.east_m) == pytest.approx((1000.0, 0.0), abs=0.05)
    assert a.alt_m == pytest.approx(120.0) and a.acceptance_radius_m == 30.0
    assert a.yaw_rad is None  # ArduPlane ignores NAV_WAYPOINT yaw
    assert b.alt_m == pytest.approx(120.0)  # 970 AMSL - 850
    assert (c.north_m, c.east_m, c.alt_m) == pytest.approx((0.0, 500.0, 100.0), abs=0.05)


def test_relative_altitudes_use_the_home_altitude():
    plan = plan_from_mission(mission(), GeoOrigin(-19.87, -43.96, 800.0), home_alt_amsl_m=850.0)
    assert plan.waypoints[0].alt_m == pytest.approx(170.0)  # 120 above home, home 50 above origin
    assert plan.waypoints[1].alt_m == pytest.approx(170.0)  # 970 AMSL


def test_fence_exclusions_become_no_fly_zones_and_inclusions_do_not():
    plan = plan_from_mission(mission(), ORIGIN, 850.0, fence=fence())
    circle, poly = plan.zones
    assert isinstance(circle, CircleZone) and circle.radius_m == 80.0
    assert (circle.north_m, circle.east_m) == pytest.approx((500.0, 200.0), abs=0.05)
    assert isinstance(poly, PolygonZone) and len(poly.vertices_ne_m) == 4


def test_scenario_plan_skips_the_start_and_keeps_yaws():
    sc = load_builtin("head-on")
    plan = plan_from_scenario(sc)
    assert [(w.north_m, w.east_m) for w in plan.waypoints] == [(3000.0, 0.0)]
    downloaded = plan_from_mission(
        Mission(
            (
                item(0, 0, 0, 850.0, C.MAV_FRAME_GLOBAL),
                item(1, 2, 1, 120.0),  # within 5 m of head-on's mission[0] (yaw 0)
                item(2, 3000, 0, 120.0),  # head-on's goal: no yaw given
            )
        ),
        ORIGIN,
        850.0,
    )
    yawed = with_yaws_from(downloaded, sc)
    assert yawed.waypoints[0].yaw_rad == 0.0 and yawed.waypoints[1].yaw_rad is None


def test_mission_download_over_our_link_from_a_mission_server():
    clock = ManualClock(0.0)
    port = MemoryPort(clock)
    ap = Autopilot()
    server = MissionServer(system_id=1, component_id=1)
    server.load(mission())
    parser = mavlink.MAVLink(None, 1, 1)

    class Pump:
        """The vehicle side: answer whatever the companion wrote."""

        def read(self, timeout_s):
            for buf in port.sent:
                for msg in parser.parse_buffer(buf) or []:
                    for reply in server.handle(msg, clock()):
                        port.inbox.extend(ap.pack(reply))
            port.sent.clear()
            clock.advance(0.01)
            data = bytes(port.inbox)
            port.inbox.clear()
            return data

        def write(self, data):
            port.sent.append(bytes(data))

        def close(self):
            pass

    pump = Pump()
    link = Link(lambda: pump, clock=clock, wall_clock=clock)
    port.inbox += ap.heartbeat()
    link.poll()
    assert link.connected
    seen = []
    decoder = Decoder(link.target_system, StateAssembler(ORIGIN))
    got = download(link, decoder, C.MAV_MISSION_TYPE_MISSION, seen.append)
    assert any(isinstance(v, MissionMessage) and v.kind == "MISSION_COUNT" for v in seen)
    assert [replace(i, current=0) for i in got.items] == list(mission().items)  # server marks seq 1
    assert link.counters["tx.MISSION_REQUEST_INT"] == len(mission())
    assert link.counters["tx.MISSION_ACK"] == 1


def test_plan_file_mission_and_its_exclusion_fence(tmp_path):
    from companion.fly.startup import load_flight_plan
    from mission.files import write_mission_file
    from mission.geofence import FenceCircle, Geofence
    from mission.plan import MissionPlan

    lat, lon, _ = ned_to_geodetic(500.0, 200.0, 0.0, ORIGIN)
    fence = Geofence(
        circles=(
            FenceCircle(float(lat), float(lon), 80.0, inclusion=False),
            FenceCircle(ORIGIN.lat_deg, ORIGIN.lon_deg, 5000.0, inclusion=True),
        )
    )
    path = tmp_path / "m.plan"
    write_mission_file(path, MissionPlan(mission=mission(), fence=fence), allow_loss=True)
    plan = load_flight_plan(str(path), ORIGIN, 850.0)
    assert len(plan.waypoints) == 3 and plan.source == str(path)
    (zone,) = plan.zones
    assert isinstance(zone, CircleZone) and zone.radius_m == pytest.approx(80.0)
    assert (zone.north_m, zone.east_m) == pytest.approx((500.0, 200.0), abs=0.1)
