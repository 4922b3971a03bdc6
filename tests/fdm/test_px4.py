"""fdm.px4, the PX4 personality, without sockets or JSBSim: mode encoding, mode-change rules
and their answers, OFFBOARD entry, the offboard-loss failsafe on an injected vehicle clock,
setpoint semantics (frames, type_mask, loiter / tangent line / curvature / course), the path
law, PX4's bytewise parameters and the mission convention without a home item."""

from __future__ import annotations

import math
import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from fdm.aircraft import AircraftState
from fdm.autopilot import AUTO, LOITER, RTL
from fdm.navigation import Course, Loiter, Navigator, NavParams, Path
from fdm.params import ParamStore
from fdm.px4 import (
    OFFBOARD,
    PX4_PARAM_ALIASES,
    PX4_PARAMS,
    OffboardSetpoint,
    Px4Autopilot,
    Px4CommandHandler,
    offboard_demand,
    path_curvature,
    setpoint_from_message,
)
from fdm.telemetry import StreamScheduler, TelemetryEncoder
from mission.conventions import PX4_MODES, px4_custom_mode, px4_mode_name
from mission.frames import GeoOrigin, ned_to_geodetic
from mission.items import MissionItem
from mission.transfer import MissionServer

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
G = 9.80665
DT = 0.05  # the SITL's navigation rate


def _state(t=0.0, north=0.0, east=0.0, alt=120.0, course=0.0, speed=23.0) -> AircraftState:
    vn, ve = speed * math.cos(course), speed * math.sin(course)
    return AircraftState(
        t_s=t, north_m=north, east_m=east, down_m=-alt, vn_m_s=vn, ve_m_s=ve, vd_m_s=0.0,
        roll_rad=0.0, pitch_rad=0.0, yaw_rad=course, p_rad_s=0.0, q_rad_s=0.0, r_rad_s=0.0,
        airspeed_m_s=speed, groundspeed_m_s=speed, course_rad=course, lat_deg=0.0,
        lon_deg=0.0, alt_amsl_m=850.0 + alt, climb_m_s=0.0, throttle=0.5,
    )  # fmt: skip


def _wp(seq: int, north: float, east: float) -> MissionItem:
    lat, lon, _ = ned_to_geodetic(north, east, 0.0, ORIGIN)
    return MissionItem(
        seq=seq, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=M.MAV_CMD_NAV_WAYPOINT,
        x=int(round(float(lat) * 1e7)), y=int(round(float(lon) * 1e7)), z=120.0,
    )  # fmt: skip


MISSION = (_wp(0, 800.0, 0.0), _wp(1, 800.0, 800.0))


def _params(**overrides) -> ParamStore:
    return ParamStore(PX4_PARAMS, overrides=overrides, aliases=PX4_PARAM_ALIASES, bytewise=True)


def _vehicle(**overrides):
    params = _params(**overrides)
    ap = Px4Autopilot(ORIGIN, params, mission=MISSION)
    clock = {"t": 0.0}
    handler = Px4CommandHandler(
        ap, params, StreamScheduler(), TelemetryEncoder(),
        lambda: (clock["t"], _state(clock["t"])), system_id=lambda: 1,
    )  # fmt: skip
    ap.update(_state(0.0))  # the start mode (MISSION) is entered at the first step
    ap.drain_events()
    return ap, handler, clock


_MAV = M.MAVLink(None, srcSystem=255, srcComponent=190)


def _send(handler, msg, t):
    msg.pack(_MAV)
    return handler.handle(msg, t)


def _set_mode(handler, t, main, sub=0, base=M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
    msg = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_MODE, 0, base, main, sub,
                                         0, 0, 0, 0)  # fmt: skip
    (ack,) = _send(handler, msg, t)
    return ack.result


def _setpoint_msg(north=1500.0, east=900.0, alt=150.0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                  mask=0b0000_1111_1111_1000, v=(0.0, 0.0), a=(0.0, 0.0)):  # fmt: skip
    lat, lon, _ = ned_to_geodetic(north, east, 0.0, ORIGIN)
    return M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, frame, mask, int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)), alt,
        v[0], v[1], 0.0, a[0], a[1], 0.0, 0.0, 0.0,
    )  # fmt: skip


def _stream(ap, handler, t0, t1, rate_hz=10.0):
    """Setpoints every 1/rate from t0 to t1 (inclusive), the mode logic stepped at 20 Hz."""
    n = int(round((t1 - t0) * rate_hz))
    for i in range(n + 1):
        t = t0 + i / rate_hz
        _send(handler, _setpoint_msg(), t)
        ap.update(_state(t))


# ------------------------------------------------------------------ encoding


@pytest.mark.parametrize(
    ("internal", "name"),
    [(AUTO, "MISSION"), (LOITER, "HOLD"), (RTL, "RTL"), (OFFBOARD, "OFFBOARD")],
)
def test_heartbeat_is_px4s_encoding(internal, name):
    ap, handler, _ = _vehicle()
    ap.mode = internal
    autopilot, base, custom, status = ap.heartbeat_fields()
    assert autopilot == M.MAV_AUTOPILOT_PX4
    assert custom == px4_custom_mode(PX4_MODES[name]) and px4_mode_name(custom) == name
    assert base & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and base & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert base & M.MAV_MODE_FLAG_AUTO_ENABLED
    assert status == M.MAV_STATE_ACTIVE
    hb = TelemetryEncoder().heartbeat(0.0, _state(), ap)
    assert (hb.autopilot, hb.type, hb.custom_mode) == (M.MAV_AUTOPILOT_PX4, M.MAV_TYPE_FIXED_WING,
                                                       custom)  # fmt: skip


def test_hold_and_mission_custom_modes_are_px4s_numbers():
    # AUTO (4) in bits 16-23, the sub mode in bits 24-31 (px4_custom_mode.h)
    assert px4_custom_mode(PX4_MODES["HOLD"]) == (4 << 16) | (3 << 24)
    assert px4_custom_mode(PX4_MODES["MISSION"]) == (4 << 16) | (4 << 24)
    assert px4_custom_mode(PX4_MODES["OFFBOARD"]) == 6 << 16


# ------------------------------------------------------------------ mode changes


def test_flown_modes_are_accepted_and_the_rest_temporarily_rejected():
    ap, handler, _ = _vehicle()
    assert ap.mode_name == "MISSION"
    assert _set_mode(handler, 1.0, 4, 3) == M.MAV_RESULT_ACCEPTED and ap.mode_name == "HOLD"
    assert _set_mode(handler, 1.0, 4, 5) == M.MAV_RESULT_ACCEPTED and ap.mode_name == "RTL"
    assert _set_mode(handler, 1.0, 4, 4) == M.MAV_RESULT_ACCEPTED and ap.mode_name == "MISSION"
    for main, sub, label in ((3, 0, "Position"), (1, 0, "Manual"), (4, 6, "Land")):
        assert _set_mode(handler, 1.0, main, sub) == M.MAV_RESULT_TEMPORARILY_REJECTED
        texts = [e.text for e in ap.drain_events() if e.kind == "statustext"]
        assert texts[-1] == f"Switching to {label} is currently not available"
        assert ap.mode_name == "MISSION"
    # without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, or NaN: denied
    assert _set_mode(handler, 1.0, 4, 3, base=0) == M.MAV_RESULT_DENIED
    assert _set_mode(handler, 1.0, math.nan, 3) == M.MAV_RESULT_DENIED


def test_set_mode_message_takes_the_packed_custom_mode():
    ap, handler, _ = _vehicle()
    msg = M.MAVLink_set_mode_message(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                     px4_custom_mode(PX4_MODES["RTL"]))  # fmt: skip
    (ack,) = _send(handler, msg, 1.0)
    assert ack.result == M.MAV_RESULT_ACCEPTED and ap.mode_name == "RTL"


def test_commands_answer_as_px4():
    ap, handler, _ = _vehicle()

    def command(cmd, *params):
        p = (list(params) + [0.0] * 7)[:7]
        (ack, *_) = _send(handler, M.MAVLink_command_long_message(1, 1, cmd, 0, *p), 1.0)
        return ack.result

    assert command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == M.MAV_RESULT_ACCEPTED
    assert ap.mode_name == "RTL"
    assert command(M.MAV_CMD_MISSION_START) == M.MAV_RESULT_ACCEPTED
    assert ap.mode_name == "MISSION"
    assert command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert ap.armed
    assert command(M.MAV_CMD_GUIDED_CHANGE_HEADING, 0, 90) == M.MAV_RESULT_UNSUPPORTED
    assert command(M.MAV_CMD_NAV_LOITER_UNLIM) == M.MAV_RESULT_UNSUPPORTED
    ap.set_mission(())
    assert command(M.MAV_CMD_MISSION_START) == M.MAV_RESULT_DENIED


def test_do_reposition_switches_to_hold_and_moves_the_loiter_point():
    ap, handler, _ = _vehicle()
    lat, lon, _ = ned_to_geodetic(-500.0, 300.0, 0.0, ORIGIN)
    msg = M.MAVLink_command_int_message(
        1, 1, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_DO_REPOSITION, 0, 0, -1,
        M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan,
        int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)), 850.0 + 130.0,
    )  # fmt: skip
    (ack,) = _send(handler, msg, 1.0)
    assert ack.result == M.MAV_RESULT_ACCEPTED and ap.mode_name == "HOLD"
    demand = ap.update(_state(1.05))
    assert isinstance(demand, Loiter)
    assert demand.center_ne == pytest.approx((-500.0, 300.0), abs=0.5)
    assert demand.altitude_m == pytest.approx(130.0)
    assert demand.radius_m == 80.0  # NAV_LOITER_RAD


# ------------------------------------------------------------------ offboard entry


def test_offboard_is_refused_without_a_stream_and_with_a_short_one():
    ap, handler, _ = _vehicle()
    assert _set_mode(handler, 1.0, 6) == M.MAV_RESULT_TEMPORARILY_REJECTED
    texts = [e.text for e in ap.drain_events() if e.kind == "statustext"]
    assert texts == ["Switching to Offboard is currently not available"]
    _stream(ap, handler, 2.0, 2.9)  # 0.9 s of stream
    assert _set_mode(handler, 2.9, 6) == M.MAV_RESULT_TEMPORARILY_REJECTED
    _stream(ap, handler, 3.0, 3.0)  # 1.0 s
    assert _set_mode(handler, 3.0, 6) == M.MAV_RESULT_ACCEPTED and ap.mode_name == "OFFBOARD"


def test_offboard_is_refused_when_the_stream_went_stale():
    ap, handler, _ = _vehicle()
    _stream(ap, handler, 0.0, 2.0)
    # 1.0 s after the last setpoint (COM_OF_LOSS_T) the stream is no longer available
    assert _set_mode(handler, 3.0, 6) == M.MAV_RESULT_TEMPORARILY_REJECTED
    # a gap of COM_OF_LOSS_T restarts the stream: 1 s of it is needed again
    _stream(ap, handler, 3.0, 3.5)
    assert _set_mode(handler, 3.5, 6) == M.MAV_RESULT_TEMPORARILY_REJECTED


def test_bad_setpoints_are_dropped_and_count_for_nothing():
    ap, handler, _ = _vehicle()
    for t in (0.0, 0.5, 1.0, 1.5):
        _send(handler, _setpoint_msg(frame=M.MAV_FRAME_LOCAL_NED), t)  # not a global frame
        _send(handler, _setpoint_msg(mask=0x0FFF), t)  # everything ignored
        _send(handler, _setpoint_msg(alt=math.nan), t)
    assert handler.counters["bad_setpoints"] == 12 and handler.counters["setpoints"] == 0
    assert _set_mode(handler, 1.5, 6) == M.MAV_RESULT_TEMPORARILY_REJECTED


# ------------------------------------------------------------------ offboard loss


def _into_offboard(**overrides):
    ap, handler, _ = _vehicle(**overrides)
    _stream(ap, handler, 0.0, 2.0)
    assert _set_mode(handler, 2.0, 6) == M.MAV_RESULT_ACCEPTED
    ap.drain_events()
    return ap, handler


def _run_until_change(ap, t0, t_max):
    t = t0
    while t <= t_max + 1e-9:
        ap.update(_state(t))
        if ap.mode != OFFBOARD:
            return t
        t = round(t + DT, 6)
    return None


@pytest.mark.parametrize(
    ("overrides", "action"),
    [
        ({"COM_OBL_RC_ACT": 5}, "HOLD"),
        ({"COM_OBL_RC_ACT": 3}, "RTL"),
        ({}, "RTL"),  # default: Position mode; no RC -> NAV_RCL_ACT (2, Return)
        ({"NAV_RCL_ACT": 1}, "HOLD"),
        ({"COM_OBL_RC_ACT": 1, "NAV_RCL_ACT": 1}, "HOLD"),
        ({"COM_OBL_RC_ACT": 5, "COM_OF_LOSS_T": 2.5}, "HOLD"),
    ],
)
def test_offboard_loss_engages_at_com_of_loss_t_of_vehicle_time(overrides, action):
    ap, handler = _into_offboard(**overrides)
    loss_t = ap.params.get("COM_OF_LOSS_T")
    last = 2.0  # the last setpoint
    t_change = _run_until_change(ap, 2.05, 10.0)
    # PX4: offboard available while now < last + COM_OF_LOSS_T
    assert t_change == pytest.approx(last + loss_t, abs=1e-6)
    assert ap.mode_name == action and ap.failsafe
    events = ap.drain_events()
    assert [e.text for e in events if e.kind == "statustext"] == ["Failsafe activated"]
    assert [e.text for e in events if e.kind == "mode_change"] == [action]
    # the loss, with the vehicle time of the last setpoint taken (for the truth log)
    assert [(e.t_s, e.ref_s) for e in events if e.kind == "offboard_loss"] == [
        (pytest.approx(last + loss_t, abs=1e-6), last)
    ]
    assert ap.heartbeat_fields()[3] == M.MAV_STATE_CRITICAL


def test_a_resumed_stream_returns_to_offboard_and_a_gcs_mode_change_takes_over():
    ap, handler = _into_offboard(COM_OBL_RC_ACT=5)
    assert _run_until_change(ap, 2.05, 5.0) == pytest.approx(3.0)
    _stream(ap, handler, 4.0, 4.0)  # the condition clears: back to the intended mode
    assert ap.mode_name == "OFFBOARD" and not ap.failsafe
    assert _run_until_change(ap, 4.05, 8.0) == pytest.approx(5.0)
    assert _set_mode(handler, 5.5, 4, 5) == M.MAV_RESULT_ACCEPTED  # the GCS: RTL
    _stream(ap, handler, 6.0, 7.0)
    assert ap.mode_name == "RTL" and not ap.failsafe


def test_unmodelled_loss_actions_are_refused():
    params = _params()
    for name, value in (("COM_OBL_RC_ACT", 4), ("COM_OBL_RC_ACT", 7), ("NAV_RCL_ACT", 0)):
        assert not params.set(name, value)
    assert params.set("COM_OBL_RC_ACT", 5) and params.get("COM_OBL_RC_ACT") == 5


# ------------------------------------------------------------------ setpoint semantics


def test_setpoint_frames_and_type_mask():
    home_alt = 20.0  # home 20 m above the origin
    rel = setpoint_from_message(_setpoint_msg(alt=100.0), ORIGIN, home_alt)
    assert rel.altitude_m == pytest.approx(120.0)
    assert rel.position_ne == pytest.approx((1500.0, 900.0), abs=0.5)
    assert rel.velocity_ne is None and rel.accel_ne is None
    amsl = setpoint_from_message(_setpoint_msg(alt=1000.0, frame=M.MAV_FRAME_GLOBAL_INT),
                                 ORIGIN, home_alt)  # fmt: skip
    assert amsl.altitude_m == pytest.approx(150.0)
    terrain = setpoint_from_message(
        _setpoint_msg(alt=100.0, frame=M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT), ORIGIN, home_alt
    )
    assert terrain.altitude_m == pytest.approx(120.0)  # terrain taken as home's elevation
    pva = setpoint_from_message(_setpoint_msg(mask=0x0C00, v=(10.0, 5.0), a=(1.0, -2.0)),
                                ORIGIN, home_alt)  # fmt: skip
    assert pva.velocity_ne == (10.0, 5.0) and pva.accel_ne == (1.0, -2.0)
    force = setpoint_from_message(_setpoint_msg(mask=0x0C00 | 512, v=(10.0, 5.0)), ORIGIN, 0.0)
    assert force.accel_ne is None  # a force setpoint is not an acceleration
    # PX4 uses a vector only when all three components are given: vz / az ignored -> unused
    no_vz = setpoint_from_message(_setpoint_msg(mask=0x0C00 | 32, v=(10.0, 5.0)), ORIGIN, 0.0)
    assert no_vz.velocity_ne is None and no_vz.accel_ne == (0.0, 0.0)
    no_az = setpoint_from_message(_setpoint_msg(mask=0x0C00 | 256, v=(10.0, 5.0)), ORIGIN, 0.0)
    assert no_az.velocity_ne == (10.0, 5.0) and no_az.accel_ne is None
    no_z = setpoint_from_message(_setpoint_msg(mask=0x0C00 | 4, v=(10.0, 5.0)), ORIGIN, 0.0)
    assert no_z.position_ne is None and no_z.altitude_m is None
    local = M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0x0FF8, 300.0, -200.0, -90.0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    sp = setpoint_from_message(local, ORIGIN, home_alt)
    assert sp.position_ne == (300.0, -200.0) and sp.altitude_m == 90.0


def test_offboard_demand_per_setpoint_kind():
    kw = {"airspeed_m_s": 23.0, "hold_altitude_m": 111.0, "loiter_radius_m": 80.0,
          "course_now_rad": 0.3}  # fmt: skip
    d, target = offboard_demand(OffboardSetpoint((100.0, 200.0), 150.0), **kw)
    assert d == Loiter(150.0, 23.0, (100.0, 200.0), 80.0, True)
    assert (target.north_m, target.east_m, target.altitude_m) == (100.0, 200.0, 150.0)
    d, _ = offboard_demand(OffboardSetpoint((100.0, 200.0), 150.0, (0.0, 20.0)), **kw)
    assert isinstance(d, Path) and d.direction_ne == pytest.approx((0.0, 1.0))
    assert d.point_ne == (100.0, 200.0) and d.curvature_1_m == 0.0
    # flying east at 20 m/s with 2 m/s^2 to the south (right of east): kappa = 2 / 400
    d, _ = offboard_demand(OffboardSetpoint((100.0, 200.0), 150.0, (0.0, 20.0), (-2.0, 0.0)), **kw)
    assert d.curvature_1_m == pytest.approx(2.0 / 400.0)
    d, target = offboard_demand(OffboardSetpoint(None, None, (-10.0, 0.0)), **kw)
    assert target is None and isinstance(d, Course)
    assert d.course_rad == pytest.approx(math.pi) and d.altitude_m == 111.0
    # acceleration along the velocity bends nothing
    assert path_curvature((20.0, 0.0), (3.0, 0.0)) == 0.0
    assert path_curvature((20.0, 0.0), (0.0, -4.0)) == pytest.approx(-4.0 / 400.0)  # left


def test_path_law_tracks_the_tangent_and_feeds_the_curvature_forward():
    nav = Navigator(NavParams(bank_limit_rad=math.radians(45.0)))
    on_line = _state(north=0.0, east=0.0, course=math.pi / 2, speed=20.0)
    assert nav.path(on_line, (0.0, 0.0), (0.0, 1.0), 0.0) == pytest.approx(0.0, abs=1e-6)
    kappa = 1.0 / 200.0
    roll = nav.path(on_line, (0.0, 0.0), (0.0, 1.0), kappa)
    assert roll == pytest.approx(math.atan(kappa * 400.0 / G), abs=1e-6)
    # left of the line (north of an eastbound track): turn right to capture it
    assert nav.path(_state(north=100.0, course=math.pi / 2), (0.0, 0.0), (0.0, 1.0)) > 0.05


def test_offboard_flies_the_setpoint_path_in_the_autopilot():
    ap, handler = _into_offboard()
    _send(handler, _setpoint_msg(mask=0x0C00, v=(0.0, 20.0), a=(-2.0, 0.0)), 2.1)
    d = ap.update(_state(2.1))
    assert isinstance(d, Path) and d.curvature_1_m == pytest.approx(2.0 / 400.0)
    assert d.altitude_m == pytest.approx(150.0)  # relative alt 150 m, home at the origin
    assert ap.target_ned == pytest.approx((1500.0, 900.0, -150.0), abs=0.5)


# ------------------------------------------------------------------ parameters, missions


def test_px4_parameters_go_bytewise_and_aliases_stay_internal():
    params = _params()
    msg = params.value_message("COM_OBL_RC_ACT")
    assert msg.param_type == M.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", msg.param_value))[0] == 0
    value = struct.unpack("<f", struct.pack("<i", 5))[0]
    (echo,) = params.handle(M.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", value,
                                                        M.MAV_PARAM_TYPE_INT32))  # fmt: skip
    assert params.get("COM_OBL_RC_ACT") == 5 and echo.param_value == value
    assert params.value_message("NAV_LOITER_RAD").param_value == 80.0
    assert params.get("WP_LOITER_RAD") == 80.0  # the shared code's name, PX4's value
    names = [m.param_id for m in params.handle(M.MAVLink_param_request_list_message(1, 1))]
    assert "COM_OF_LOSS_T" in names and "WP_LOITER_RAD" not in names
    assert params.handle(M.MAVLink_param_request_read_message(1, 1, b"WP_LOITER_RAD", -1)) == []


def test_mission_convention_has_no_home_item():
    server = MissionServer(home_at_seq0=False)
    from mission.items import Mission

    server.load(Mission(MISSION))
    assert server.current_seq == 0
    current = server.mission_current_message()
    assert (current.seq, current.total) == (0, 2)
    with pytest.raises(ValueError, match="no home item"):
        server.set_home(MISSION[0])
    ap, handler, _ = _vehicle()
    assert (ap.mission_seq, ap.mission_total) == (0, 2)
    assert ap.mission_current_fields() == (0, 2, M.MISSION_STATE_ACTIVE, 1)
    assert ap.set_current(1) and ap.mission_seq == 1
    assert not ap.set_current(2)
    events = ap.drain_events()
    assert [e.seq for e in events if e.kind == "mission_current"] == [1]


# ------------------------------------------------------------------ the SITL around it


def test_px4_sitl_reboot_fault_comes_back_in_mission_with_a_fresh_offboard_stream():
    from dataclasses import replace

    from fdm.sim import Sitl
    from mission.scenario import load_builtin
    from mission.scenario_types import AutopilotReboot, FaultsSpec

    base = load_builtin("empty-leg")
    scenario = replace(base, faults=FaultsSpec(seed=1, autopilot_reboot=AutopilotReboot(4.0)))
    sitl = Sitl(scenario, autopilot="px4")
    ap = sitl.autopilot
    handler = sitl.commands
    for _ in range(25):  # a setpoint stream 0.0 .. 2.4 s, then OFFBOARD
        _send(handler, _setpoint_msg(), sitl.state.t_s)
        sitl.run_for(0.1)
    assert _set_mode(handler, sitl.state.t_s, 6) == M.MAV_RESULT_ACCEPTED
    sitl.run_for(0.5)
    assert ap.mode_name == "OFFBOARD"
    sitl.run_for(6.0)  # the reboot at 4 s and its silence
    assert ap.mode_name == "MISSION" and ap.armed and ap.mission_total == len(base.mission) - 1
    assert ap.heartbeat_fields()[2] == px4_custom_mode(PX4_MODES["MISSION"])
    assert ap.offboard.last_s is None  # the stream is forgotten: PX4 needs it again
    assert _set_mode(handler, sitl.state.t_s, 6) == M.MAV_RESULT_TEMPORARILY_REJECTED


def test_a_finished_mission_loiters_at_its_last_waypoint_in_mission():
    ap, handler, _ = _vehicle()
    nav = Navigator(NavParams(bank_limit_rad=math.radians(45.0), loiter_radius_m=80.0))
    n = e = 0.0
    course, speed, t = 0.0, 23.0, 0.0
    events = []
    while t < 200.0:
        st = _state(t, n, e, 120.0, course, speed)
        roll = nav.fly(st, ap.update(st))
        course += G * math.tan(roll) / speed * DT
        n += speed * math.cos(course) * DT
        e += speed * math.sin(course) * DT
        t = round(t + DT, 6)
        events.extend(ap.drain_events())
    assert [ev.seq for ev in events if ev.kind == "item_reached"] == [0, 1]
    assert "Mission finished, loitering" in [ev.text for ev in events if ev.kind == "statustext"]
    assert ap.mode_name == "MISSION" and ap.mission_state == M.MISSION_STATE_COMPLETE
    assert ap.mission_current_fields()[:3] == (1, 2, M.MISSION_STATE_COMPLETE)
    demand = ap.update(_state(t, n, e, 120.0, course, speed))
    assert isinstance(demand, Loiter) and demand.radius_m == 80.0
    assert demand.center_ne == pytest.approx((800.0, 800.0), abs=0.5)
    assert math.dist((n, e), (800.0, 800.0)) < 80.0 * 1.5
