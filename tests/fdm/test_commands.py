"""fdm.commands: every command is acknowledged with ArduPlane's MAV_RESULT; guided steering,
parameters and stream control change what the autopilot and scheduler really do."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fdm.aircraft import AircraftState
from fdm.autopilot import AUTO, GUIDED, LOITER, RTL, Autopilot
from fdm.commands import CommandHandler
from fdm.endpoint import MavlinkFramer
from fdm.navigation import Bank, Course, Leg, Loiter
from fdm.params import DEFAULT_PARAMS, ParamStore
from fdm.telemetry import CAPABILITIES, StreamScheduler, TelemetryEncoder
from mission.frames import GeoOrigin, geodetic_to_ned, ned_to_geodetic
from mission.items import MissionItem

M = mavlink
ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
NAN = float("nan")


def state(t=0.0, north=100.0, east=50.0, alt=120.0):
    return AircraftState(
        t_s=t, north_m=north, east_m=east, down_m=-alt, vn_m_s=23.0, ve_m_s=0.0, vd_m_s=0.0,
        roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0, p_rad_s=0.0, q_rad_s=0.0, r_rad_s=0.0,
        airspeed_m_s=23.0, groundspeed_m_s=23.0, course_rad=0.0, lat_deg=-19.87, lon_deg=-43.96,
        alt_amsl_m=850.0 + alt, climb_m_s=0.0, throttle=0.5,
    )  # fmt: skip


def wire(msg, system=255, component=190):
    """Pack and decode, so the message carries a real header (source ids)."""
    mav = M.MAVLink(None, srcSystem=system, srcComponent=component)
    return MavlinkFramer().feed(msg.pack(mav))[0]


@pytest.fixture
def rig():
    params = ParamStore()
    mission = (
        MissionItem(seq=0, frame=0, command=16, x=-198700000, y=-439600000, z=850.0),
        MissionItem(seq=1, frame=6, command=16, x=-198600000, y=-439600000, z=120.0),
    )
    ap = Autopilot(ORIGIN, params, mode=AUTO, mission=mission)
    st = state()
    ap.update(st)
    ap.drain_events()
    sched = StreamScheduler()
    handler = CommandHandler(
        ap, params, sched, TelemetryEncoder(), lambda: (st.t_s, st), system_id=lambda: 1
    )
    return handler, ap, params, sched, st


def long(cmd, *p, target=(1, 1)):
    p = list(p) + [0.0] * (7 - len(p))
    return wire(M.MAVLink_command_long_message(target[0], target[1], cmd, 0, *p))


def cint(cmd, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0, frame=M.MAV_FRAME_GLOBAL_INT):
    return wire(M.MAVLink_command_int_message(1, 1, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z))


def ack_of(replies):
    acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1, replies
    return acks[0]


def result(handler, msg):
    return ack_of(handler.handle(msg, 0.0)).result


def latlon_e7(north, east):
    lat, lon, _ = ned_to_geodetic(north, east, 0.0, ORIGIN)
    return int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7))


def test_unsupported_command_gets_unsupported_addressed_to_sender(rig):
    handler = rig[0]
    ack = ack_of(handler.handle(long(M.MAV_CMD_DO_DIGICAM_CONTROL), 0.0))
    assert ack.command == M.MAV_CMD_DO_DIGICAM_CONTROL
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    assert (ack.target_system, ack.target_component) == (255, 190)


@pytest.mark.parametrize("cmd", [0, 16, 176, 192, 400, 511, 512, 43000, 43001, 43002, 65535])
@pytest.mark.parametrize("value", [NAN, float("inf"), -1e30, 1e30, -1.0, 0.0])
def test_every_command_with_any_parameter_gets_exactly_one_ack(rig, cmd, value):
    handler, ap = rig[0], rig[1]
    for msg in (long(cmd, *([value] * 7)), cint(cmd, value, value, value, value, z=value)):
        ack = ack_of(handler.handle(msg, 0.0))
        assert ack.result in (0, 1, 2, 3, 4)
    assert ap.mode in (AUTO, GUIDED, LOITER, RTL, 0, 1, 5, 12, 13)


def test_commands_for_other_systems_are_not_answered(rig):
    handler = rig[0]
    assert handler.handle(long(M.MAV_CMD_DO_SET_MODE, 1, 15, target=(7, 1)), 0.0) == []
    assert handler.handle(long(M.MAV_CMD_DO_SET_MODE, 1, 15, target=(1, 50)), 0.0) == []
    assert handler.counters["not_for_us"] == 2
    assert rig[1].mode == AUTO


def test_do_set_mode_results(rig):
    handler, ap = rig[0], rig[1]
    custom = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert result(handler, long(M.MAV_CMD_DO_SET_MODE, custom, 15)) == M.MAV_RESULT_ACCEPTED
    assert ap.mode == GUIDED
    assert result(handler, long(M.MAV_CMD_DO_SET_MODE, custom, 99)) == M.MAV_RESULT_FAILED
    assert result(handler, long(M.MAV_CMD_DO_SET_MODE, custom, NAN)) == M.MAV_RESULT_DENIED
    assert result(handler, long(M.MAV_CMD_DO_SET_MODE, 0, 12)) == M.MAV_RESULT_DENIED
    assert ap.mode == GUIDED
    ack = ack_of(handler.handle(wire(M.MAVLink_set_mode_message(1, custom, 12)), 0.0))
    assert ack.command == M.MAV_CMD_DO_SET_MODE and ack.result == M.MAV_RESULT_ACCEPTED
    assert ap.mode == LOITER


def test_arm_disarm(rig):
    handler, ap = rig[0], rig[1]
    arm = M.MAV_CMD_COMPONENT_ARM_DISARM
    assert result(handler, long(arm, 1)) == M.MAV_RESULT_ACCEPTED
    assert result(handler, long(arm, 0)) == M.MAV_RESULT_FAILED  # flying
    assert ap.armed
    assert result(handler, long(arm, 2)) == M.MAV_RESULT_DENIED
    assert result(handler, long(arm, NAN)) == M.MAV_RESULT_DENIED
    assert result(handler, long(arm, 0, 21196)) == M.MAV_RESULT_ACCEPTED
    assert not ap.armed


def test_mission_start_and_rtl_and_loiter(rig):
    handler, ap = rig[0], rig[1]
    assert result(handler, long(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)) == M.MAV_RESULT_ACCEPTED
    assert ap.mode == RTL
    assert result(handler, long(M.MAV_CMD_NAV_LOITER_UNLIM)) == M.MAV_RESULT_ACCEPTED
    assert ap.mode == LOITER
    assert result(handler, long(M.MAV_CMD_MISSION_START)) == M.MAV_RESULT_ACCEPTED
    assert ap.mode == AUTO


def test_do_reposition_needs_flag_outside_guided(rig):
    handler, ap, _, _, st = rig
    x, y = latlon_e7(1500.0, -300.0)
    msg = cint(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, x, y, 1000.0)
    assert result(handler, msg) == M.MAV_RESULT_FAILED
    assert ap.mode == AUTO
    flag = M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    msg = cint(M.MAV_CMD_DO_REPOSITION, -1, flag, 0, NAN, x, y, 1000.0)
    assert result(handler, msg) == M.MAV_RESULT_ACCEPTED
    assert ap.mode == GUIDED
    demand = ap.update(st)
    assert isinstance(demand, Loiter)
    assert demand.center_ne == pytest.approx((1500.0, -300.0), abs=0.05)
    assert demand.altitude_m == pytest.approx(150.0)
    assert demand.radius_m == pytest.approx(abs(rig[2].get("WP_LOITER_RAD")))
    # in GUIDED no flag is needed; param3 sets the radius, param4 != 0 counter-clockwise
    msg = cint(M.MAV_CMD_DO_REPOSITION, -1, 0, 250.0, 1.0, x, y, 100.0, frame=6)
    assert result(handler, msg) == M.MAV_RESULT_ACCEPTED
    demand = ap.update(st)
    assert (demand.radius_m, demand.clockwise, demand.altitude_m) == (250.0, False, 100.0)


@pytest.mark.parametrize(
    "x,y,z,frame",
    [
        (910_000_000, 0, 1000.0, M.MAV_FRAME_GLOBAL_INT),  # latitude > 90
        (-198_600_000, 1_900_000_000, 1000.0, M.MAV_FRAME_GLOBAL_INT),  # longitude > 180
        (-198_600_000, -439_600_000, NAN, M.MAV_FRAME_GLOBAL_INT),  # NaN altitude
        (-198_600_000, -439_600_000, 500.0, M.MAV_FRAME_GLOBAL_INT),  # underground
        (-198_600_000, -439_600_000, 100.0, M.MAV_FRAME_LOCAL_NED),  # not a global frame
    ],
)
def test_do_reposition_out_of_range_denied_and_target_kept(rig, x, y, z, frame):
    handler, ap, _, _, st = rig
    flag = M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    msg = cint(M.MAV_CMD_DO_REPOSITION, -1, flag, 0, 0, x, y, z, frame=frame)
    assert result(handler, msg) == M.MAV_RESULT_DENIED
    assert ap.mode == AUTO


def test_guided_change_heading(rig):
    handler, ap, _, _, st = rig
    heading = M.MAV_CMD_GUIDED_CHANGE_HEADING
    assert result(handler, cint(heading, 0, 90.0, 5.0)) == M.MAV_RESULT_FAILED  # not GUIDED
    ap.set_mode(GUIDED)
    for bad in ((0, 360.0), (0, -1.0), (0, NAN), (2, 90.0), (NAN, 90.0)):
        assert result(handler, cint(heading, *bad)) == M.MAV_RESULT_DENIED, bad
    assert result(handler, cint(heading, 0, 270.0, 2.0)) == M.MAV_RESULT_ACCEPTED
    demand = ap.update(st)
    assert isinstance(demand, Course)
    assert math.degrees(demand.course_rad) == pytest.approx(-90.0)
    assert math.tan(demand.max_roll_rad) * 9.80665 == pytest.approx(2.0)
    # no timeout: still a heading demand much later
    later = state(t=3600.0)
    assert isinstance(ap.update(later), Course)


def test_guided_change_speed_and_altitude(rig):
    handler, ap, params, _, st = rig
    speed, alt = M.MAV_CMD_GUIDED_CHANGE_SPEED, M.MAV_CMD_GUIDED_CHANGE_ALTITUDE
    assert result(handler, cint(speed, 0, 25.0)) == M.MAV_RESULT_FAILED
    assert result(handler, cint(alt, z=150.0, frame=6)) == M.MAV_RESULT_FAILED
    ap.set_mode(GUIDED)
    assert result(handler, cint(speed, 1, 25.0)) == M.MAV_RESULT_DENIED  # ground speed
    assert result(handler, cint(speed, 0, params.get("AIRSPEED_MAX") + 1)) == M.MAV_RESULT_DENIED
    assert result(handler, cint(speed, 0, NAN)) == M.MAV_RESULT_DENIED
    assert result(handler, cint(speed, 0, 27.0)) == M.MAV_RESULT_ACCEPTED
    for z, frame in ((0.0, 6), (-1.0, 6), (NAN, 6), (150.0, M.MAV_FRAME_LOCAL_NED)):
        assert result(handler, cint(alt, z=z, frame=frame)) == M.MAV_RESULT_DENIED
    assert result(handler, cint(alt, z=170.0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT)) == 0
    demand = ap.update(st)
    assert (demand.airspeed_m_s, demand.altitude_m) == (27.0, 170.0)
    # COMMAND_LONG form: altitude in param7, relative to home
    assert result(handler, long(alt, 0, 0, 0, 0, 0, 0, 140.0)) == M.MAV_RESULT_ACCEPTED
    assert ap.update(st).altitude_m == 140.0


def test_guided_mission_item_current_2(rig):
    handler, ap, _, _, st = rig
    x, y = latlon_e7(-800.0, 400.0)

    def item(current=2, z=130.0, frame=6):
        return wire(
            M.MAVLink_mission_item_int_message(1, 1, 0, frame, 16, current, 1, 0, 0, 0, 0, x, y, z)
        )

    ack = handler.handle(item(), 0.0)[0]
    assert ack.get_type() == "MISSION_ACK" and ack.type == M.MAV_MISSION_ERROR
    ap.set_mode(GUIDED)
    assert handler.handle(item(z=NAN), 0.0)[0].type == M.MAV_MISSION_INVALID_PARAM7
    assert handler.handle(item(), 0.0)[0].type == M.MAV_MISSION_ACCEPTED
    demand = ap.update(st)
    assert demand.center_ne == pytest.approx((-800.0, 400.0), abs=0.05)
    assert demand.altitude_m == pytest.approx(130.0)
    assert handler.handle(item(current=3, z=160.0), 0.0)[0].type == M.MAV_MISSION_ACCEPTED
    demand = ap.update(st)
    assert demand.center_ne == pytest.approx((-800.0, 400.0), abs=0.05)
    assert demand.altitude_m == pytest.approx(160.0)


def test_set_position_target_global_int_changes_altitude_only(rig):
    handler, ap, _, _, st = rig
    ap.set_mode(GUIDED)
    before = ap.update(st)

    def target(alt, mask=0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        return wire(
            M.MAVLink_set_position_target_global_int_message(
                0, 1, 1, frame, mask, 10_000_000, 20_000_000, alt, 0, 0, 0, 0, 0, 0, 0, 0
            )
        )

    assert handler.handle(target(200.0), 0.0) == []
    after = ap.update(st)
    assert after.center_ne == before.center_ne  # lat/lon ignored, as Plane does
    assert after.altitude_m == pytest.approx(200.0)
    handler.handle(target(NAN), 0.0)
    handler.handle(target(300.0, mask=M.POSITION_TARGET_TYPEMASK_Z_IGNORE), 0.0)
    assert ap.update(st).altitude_m == pytest.approx(200.0)
    assert handler.counters["bad_setpoints"] == 1


def test_request_message_and_capabilities(rig):
    handler = rig[0]
    replies = handler.handle(long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION), 0)
    assert ack_of(replies).result == M.MAV_RESULT_ACCEPTED
    version = [r for r in replies if r.get_type() == "AUTOPILOT_VERSION"][0]
    for cap in ("MISSION_INT", "COMMAND_INT", "MAVLINK2"):
        assert version.capabilities & getattr(M, f"MAV_PROTOCOL_CAPABILITY_{cap}")
    assert version.capabilities == CAPABILITIES
    assert version.flight_sw_version >> 24 == 4
    replies = handler.handle(long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION), 0)
    home = [r for r in replies if r.get_type() == "HOME_POSITION"][0]
    assert home.altitude == 850_000
    assert result(handler, long(M.MAV_CMD_REQUEST_MESSAGE, 9999)) == M.MAV_RESULT_FAILED
    assert result(handler, long(M.MAV_CMD_REQUEST_MESSAGE, NAN)) == M.MAV_RESULT_DENIED
    replies = handler.handle(long(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1), 0)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]


def test_set_message_interval_and_data_streams(rig):
    handler, _, _, sched, _ = rig
    gpi = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    assert result(handler, long(M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 50_000)) == 0
    assert sched.rate_hz("GLOBAL_POSITION_INT") == pytest.approx(20.0)
    replies = handler.handle(long(M.MAV_CMD_GET_MESSAGE_INTERVAL, gpi), 0)
    assert replies[1].interval_us == 50_000
    assert result(handler, long(M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, -1)) == 0
    assert sched.rate_hz("GLOBAL_POSITION_INT") == 0.0
    assert result(handler, long(M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 0)) == 0
    assert sched.rate_hz("GLOBAL_POSITION_INT") == pytest.approx(10.0)
    assert result(handler, long(M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, -5)) == M.MAV_RESULT_DENIED
    assert result(handler, long(M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, NAN)) == M.MAV_RESULT_DENIED
    assert result(handler, long(M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1e5)) == M.MAV_RESULT_FAILED
    ext = M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
    assert result(handler, long(M.MAV_CMD_SET_MESSAGE_INTERVAL, ext, 1e6)) == 0
    assert sched.rate_hz("EXTENDED_SYS_STATE") == pytest.approx(1.0)
    stream = M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_EXTRA1, 4, 1)
    assert handler.handle(wire(stream), 0.0) == []
    assert sched.rate_hz("ATTITUDE") == pytest.approx(4.0)
    stop = M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_ALL, 4, 0)
    handler.handle(wire(stop), 0.0)
    assert all(sched.rate_hz(n) == 0.0 for n in ("ATTITUDE", "VFR_HUD", "GLOBAL_POSITION_INT"))


def test_parameters_protocol_and_effect(rig):
    handler, ap, params, _, st = rig
    replies = handler.handle(wire(M.MAVLink_param_request_list_message(1, 1)), 0.0)
    assert [r.param_index for r in replies] == list(range(len(DEFAULT_PARAMS)))
    assert {r.param_count for r in replies} == {len(DEFAULT_PARAMS)}

    def pset(name, value):
        return handler.handle(
            wire(M.MAVLink_param_set_message(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)),
            0.0,
        )

    assert pset("WP_LOITER_RAD", 200.0)[0].param_value == 200.0
    ap.set_mode(LOITER)
    assert ap.update(st).radius_m == 200.0
    assert pset("WP_LOITER_RAD", NAN)[0].param_value == 200.0  # refused: old value echoed
    assert pset("ROLL_LIMIT_DEG", 400.0)[0].param_value == 45.0
    assert pset("NO_SUCH_PARAM", 1.0) == []
    assert params.refused == 3
    read = M.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1)
    assert handler.handle(wire(read), 0.0)[0].param_value == 90.0
    read = M.MAVLink_param_request_read_message(1, 1, b"", 999)
    assert handler.handle(wire(read), 0.0) == []


def test_heartbeats_feed_the_gcs_failsafe(rig):
    handler, ap, params, _, _ = rig
    params.set("FS_GCS_ENABL", 1)
    hb = wire(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), system=255)
    handler.handle(hb, 10.0)
    ap.update(state(t=10.0))
    ap.update(state(t=14.0))
    assert ap.mode == AUTO
    ap.update(state(t=16.0))
    assert ap.mode == RTL and ap.failsafe


def test_set_home_moves_rtl_target(rig):
    handler, ap, _, _, st = rig
    x, y = latlon_e7(2000.0, 0.0)
    msg = cint(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, x, y, 900.0, frame=M.MAV_FRAME_GLOBAL_INT)
    assert result(handler, msg) == M.MAV_RESULT_ACCEPTED
    n, e, _ = geodetic_to_ned(ap.home.lat_deg, ap.home.lon_deg, 850.0, ORIGIN)
    assert (float(n), float(e)) == pytest.approx((2000.0, 0.0), abs=0.05)
    ap.set_mode(RTL)
    assert ap.update(st).center_ne == pytest.approx((2000.0, 0.0), abs=0.05)
    assert result(handler, cint(M.MAV_CMD_DO_SET_HOME, 0, x=0, y=0, z=900.0)) == 2


def test_set_home_altitude_frames_as_arduplane(rig):
    """DO_SET_HOME's z: AMSL in GLOBAL frames and in COMMAND_LONG (ArduPilot's frame for it),
    above the current home in the relative frames."""
    handler, ap, _, _, _ = rig
    x, y = latlon_e7(500.0, 0.0)
    amsl = cint(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, x, y, 900.0, frame=M.MAV_FRAME_GLOBAL_INT)
    assert result(handler, amsl) == M.MAV_RESULT_ACCEPTED
    assert ap.home_altitude_m() == pytest.approx(50.0)  # above the origin (850 m AMSL)
    rel = cint(M.MAV_CMD_DO_SET_HOME, 0, x=x, y=y, z=20.0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT)
    assert result(handler, rel) == M.MAV_RESULT_ACCEPTED
    assert ap.home_altitude_m() == pytest.approx(70.0)
    assert result(handler, long(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, x * 1e-7, y * 1e-7, 860.0)) == 0
    assert ap.home_altitude_m() == pytest.approx(10.0)


def test_set_attitude_target_banks_for_three_seconds_in_guided(rig):
    handler, ap, _, _, _ = rig

    def attitude(roll_deg, mask=0, q=None):
        half = math.radians(roll_deg) / 2
        q = q or [math.cos(half), math.sin(half), 0.0, 0.0]
        return wire(M.MAVLink_set_attitude_target_message(0, 1, 1, mask, q, 0, 0, 0, 0.5))

    handler.handle(attitude(20.0), 1.0)
    assert isinstance(ap.update(state(t=1.0)), Leg)  # AUTO: ignored
    ap.set_mode(GUIDED)
    handler.handle(attitude(20.0), 1.0)
    demand = ap.update(state(t=2.0))
    assert isinstance(demand, Bank) and math.degrees(demand.roll_rad) == pytest.approx(20.0)
    assert isinstance(ap.update(state(t=3.9)), Bank)
    assert isinstance(ap.update(state(t=4.1)), Loiter)  # 3 s hold expired
    handler.handle(attitude(80.0), 5.0)
    assert math.degrees(ap.update(state(t=5.0)).roll_rad) == pytest.approx(45.0)  # limit
    handler.handle(attitude(0.0, q=[NAN, 0.0, 0.0, 0.0]), 9.0)
    handler.handle(attitude(10.0, mask=M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE), 9.0)
    assert isinstance(ap.update(state(t=9.0)), Loiter)
    assert handler.counters["bad_setpoints"] == 1


def test_timesync_answered_with_sim_time(rig):
    handler = rig[0]
    (reply,) = handler.handle(wire(M.MAVLink_timesync_message(0, 123456789)), 42.5)
    assert (reply.tc1, reply.ts1) == (42_500_000_000, 123456789)
    assert handler.handle(wire(M.MAVLink_timesync_message(5, 1)), 1.0) == []


def test_ftp_requests_get_nak_unknown_command(rig):
    handler = rig[0]
    request = bytearray(251)
    request[0:2] = (41).to_bytes(2, "little")
    request[3] = 4  # OpenFileRO
    request[12:28] = b"@PARAM/param.pck"
    msg = wire(M.MAVLink_file_transfer_protocol_message(0, 1, 1, list(request)))
    (nak,) = handler.handle(msg, 0.0)
    payload = bytes(nak.payload)
    assert int.from_bytes(payload[0:2], "little") == 42
    assert (payload[3], payload[4], payload[5], payload[12]) == (129, 1, 4, 7)
    assert (nak.target_system, nak.target_component) == (255, 190)
    request[3] = 128  # an ACK from a client is not a request
    assert (
        handler.handle(wire(M.MAVLink_file_transfer_protocol_message(0, 1, 1, list(request))), 0)
        == []
    )
