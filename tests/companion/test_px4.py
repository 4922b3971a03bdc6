"""PX4 in the companion: PX4 heartbeats decoded, the autopilot auto-detected, the takeover rules
in PX4 terms (stream before OFFBOARD, stop on a pilot's change, hand-back modes), the offboard
setpoint's values and encoding from a known curve, a PX4 mission without a home item, and the
runner against an in-memory PX4 stand-in (tests only)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion import encode
from companion.commands import PositionTarget, Px4ModeRequest
from companion.decode import decode_heartbeat
from companion.fly.app import resolve_autopilot, setpoint_config
from companion.fly.flight_plan import FlightPlan, plan_from_mission
from companion.fly.runner import FlyConfig, Runner
from companion.fly.startup import px4_failsafe_text
from companion.guidance.vector_field import GuidanceParams, PathTable
from companion.link import Link
from companion.setpoints import SetpointConfig, SetpointStream, offboard_target
from companion.state import VehicleState, Waypoint
from companion.takeover import PX4_RULES, Phase, Takeover, TakeoverConfig
from mission.conventions import PX4_MODES, px4_custom_mode
from mission.frames import GeoOrigin, geodetic_to_ned, ned_to_geodetic
from mission.items import Mission, MissionItem
from tests.companion.fly_support import (
    Autopilot,
    FakeVehicle,
    ManualClock,
    MemoryPort,
    start_up_by_hand,
)
from tests.companion.test_fly_runner import InlineWorker, StraightPlanner

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)


def px4(name: str) -> int:
    return px4_custom_mode(PX4_MODES[name])


OFFBOARD, HOLD, MISSION, RTL, POSCTL = (
    px4(n) for n in ("OFFBOARD", "HOLD", "MISSION", "RTL", "POSCTL")
)


def px4_heartbeat(custom_mode: int, autopilot=mavlink.MAV_AUTOPILOT_PX4):
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_FIXED_WING,
        autopilot,
        mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        custom_mode,
        mavlink.MAV_STATE_ACTIVE,
        3,
    )


# -- decode ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "custom_mode, name",
    [(6 << 16, "OFFBOARD"), (4 << 16 | 3 << 24, "HOLD"), (4 << 16 | 4 << 24, "MISSION"),
     (4 << 16 | 5 << 24, "RTL"), (3 << 16, "POSCTL"), (6 << 16 | 9 << 24, "OFFBOARD")],
)  # fmt: skip
def test_px4_heartbeat_decodes_main_and_sub_modes(custom_mode, name):
    mode = decode_heartbeat(px4_heartbeat(custom_mode), 12.5)
    assert mode.name == name and mode.autopilot == "px4" and mode.armed and mode.time_s == 12.5
    assert mode.is_command_mode == (name == "OFFBOARD")
    assert not mode.is_guided  # 6 << 16 is no ArduPlane mode


def test_ardupilot_heartbeat_decodes_as_before():
    mode = decode_heartbeat(px4_heartbeat(15, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA))
    assert mode.name == "GUIDED" and mode.autopilot == "ardupilot"
    assert mode.is_guided and mode.is_command_mode and not mode.is_offboard


def test_px4_custom_mode_15_is_not_guided():
    mode = decode_heartbeat(px4_heartbeat(15))
    assert not mode.is_guided and not mode.is_command_mode


# -- autopilot detection ---------------------------------------------------------------------
def test_auto_detects_each_autopilot_from_the_heartbeat():
    assert resolve_autopilot("auto", mavlink.MAV_AUTOPILOT_PX4) == "px4"
    assert resolve_autopilot("auto", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) == "ardupilot"


def test_auto_with_neither_autopilot_is_a_clear_error_and_forcing_works():
    with pytest.raises(ValueError, match=r"HEARTBEAT.autopilot is 0, neither.*--autopilot"):
        resolve_autopilot("auto", mavlink.MAV_AUTOPILOT_GENERIC)
    assert resolve_autopilot("px4", mavlink.MAV_AUTOPILOT_GENERIC) == "px4"


def test_a_forced_autopilot_contradicting_the_heartbeat_is_refused():
    with pytest.raises(ValueError, match="HEARTBEAT says it is ardupilot"):
        resolve_autopilot("px4", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)


def test_the_link_keeps_the_adopted_heartbeats_autopilot():
    clock = ManualClock()
    port = MemoryPort()
    link = Link(lambda: port, clock=clock, wall_clock=clock)
    ap = Autopilot()
    port.inbox += ap.pack(px4_heartbeat(MISSION))
    link.poll()
    assert link.target_system == 1 and link.autopilot_id == mavlink.MAV_AUTOPILOT_PX4


def test_setpoint_scheme_and_rate_defaults_follow_the_autopilot():
    args = SimpleNamespace(setpoint=None, setpoint_rate=None, carrot_distance=400.0)
    assert setpoint_config(args, "px4") == SetpointConfig(scheme="offboard", rate_hz=10.0)
    assert setpoint_config(args, "ardupilot") == SetpointConfig()  # reposition at 5 Hz
    with pytest.raises(ValueError, match="--setpoint reposition is not for px4"):
        setpoint_config(SimpleNamespace(**{**vars(args), "setpoint": "reposition"}), "px4")
    with pytest.raises(ValueError, match="--setpoint offboard is not for ardupilot"):
        setpoint_config(SimpleNamespace(**{**vars(args), "setpoint": "offboard"}), "ardupilot")
    with pytest.raises(ValueError, match="> 2 Hz"):
        SetpointConfig(scheme="offboard", rate_hz=2.0)


# -- takeover, PX4 rules ---------------------------------------------------------------------
def run_steps(tk, t0, t1, dt=0.1, ready=True):
    out = []
    t = t0
    while t <= t1 + 1e-9:
        out.append((round(t, 3), tk.step(round(t, 3), ready)))
        t += dt
    return out


def test_px4_streams_first_and_asks_for_offboard_only_after_1_s_of_stream():
    tk = Takeover(TakeoverConfig(takeover=True, retry_s=1.0), PX4_RULES)
    assert not tk.step(0.0).command  # mode not known yet: nothing
    tk.observe_mode(MISSION, 0.0)
    assert not tk.step(0.1, ready=False).command  # no path yet: no stream, no request
    steps = run_steps(tk, 0.2, 2.5)
    assert all(d.command for _, d in steps)  # streaming while WAITING
    asked = [t for t, d in steps if d.request_mode is not None]
    assert asked and asked[0] == pytest.approx(0.2 + 1.1)  # >= 1 s after the stream began
    assert all(d.request_mode == OFFBOARD for _, d in steps if d.request_mode is not None)
    assert tk.phase is Phase.WAITING
    tk.observe_mode(OFFBOARD, 2.6)
    d = tk.step(2.6)
    assert d.command and d.request_mode is None and tk.phase is Phase.ACTIVE


def test_px4_a_break_in_the_stream_restarts_its_second():
    tk = Takeover(TakeoverConfig(takeover=True), PX4_RULES)
    tk.observe_mode(MISSION, 0.0)
    run_steps(tk, 0.0, 0.8)
    assert not tk.step(0.9, ready=False).command  # the path went away: the stream stops
    steps = run_steps(tk, 1.0, 3.0)
    asked = [t for t, d in steps if d.request_mode is not None]
    assert asked[0] == pytest.approx(2.1)


def test_px4_without_takeover_streams_but_never_asks():
    tk = Takeover(TakeoverConfig(takeover=False), PX4_RULES)
    tk.observe_mode(MISSION, 0.0)
    steps = run_steps(tk, 0.0, 5.0)
    assert all(d.command and d.request_mode is None for _, d in steps)
    tk.observe_mode(OFFBOARD, 5.1)  # a pilot selects OFFBOARD (possible: the stream runs)
    assert tk.phase is Phase.ACTIVE


def test_px4_pilot_mode_change_stops_the_stream_at_once_and_never_asks_again():
    tk = Takeover(TakeoverConfig(takeover=True), PX4_RULES)
    tk.observe_mode(OFFBOARD, 0.0)
    assert tk.step(0.0).command
    tk.observe_mode(POSCTL, 3.0)
    assert tk.phase is Phase.SUSPENDED
    assert tk.transitions[-1][2] == "mode changed to POSCTL"
    for _, d in run_steps(tk, 3.0, 10.0):
        assert not d.command and d.request_mode is None


@pytest.mark.parametrize(
    "on_complete, mode, wanted",
    [("loiter", HOLD, Px4ModeRequest(4, 3)), ("rtl", RTL, Px4ModeRequest(4, 5)),
     ("auto", MISSION, Px4ModeRequest(4, 4))],
)  # fmt: skip
def test_px4_hand_back_modes_and_the_stream_until_the_mode_shows(on_complete, mode, wanted):
    tk = Takeover(TakeoverConfig(takeover=True, on_complete=on_complete), PX4_RULES)
    tk.observe_mode(OFFBOARD, 0.0)
    tk.mission_complete(1.0)
    d = tk.step(1.0)
    assert d.request_mode == mode and PX4_RULES.request(d.request_mode) == wanted
    assert d.command  # still in OFFBOARD: keep the stream, no offboard-loss failsafe
    tk.observe_mode(mode, 1.3)
    assert tk.phase is Phase.DONE and tk.transitions[-1][2] == "handed back"
    assert not tk.step(1.4).command


def test_px4_set_mode_on_the_wire():
    msg = encode.command(Px4ModeRequest(6), 1, 1)
    assert msg.get_type() == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_DO_SET_MODE
    assert (msg.param1, msg.param2, msg.param3) == (
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        6.0,
        0.0,
    )
    hold = encode.command(Px4ModeRequest(4, 3), 1, 1)
    assert (hold.param2, hold.param3) == (4.0, 3.0)


# -- offboard setpoints ----------------------------------------------------------------------
def circle_table(radius_m: float, clockwise: bool, centre=(0.0, 0.0)) -> PathTable:
    """A full circle about ``centre``, sampled every ~1 m, with its exact tangents."""
    n = int(2 * math.pi * radius_m)
    th = np.linspace(0.0, 2.0 * math.pi, n + 1)
    sign = 1.0 if clockwise else -1.0  # theta grows clockwise in NED (north -> east)
    pts = np.column_stack([centre[0] + radius_m * np.cos(sign * th),
                           centre[1] + radius_m * np.sin(sign * th)])  # fmt: skip
    tans = sign * np.column_stack([-np.sin(sign * th), np.cos(sign * th)])
    return PathTable.from_points(pts, tans)


@pytest.mark.parametrize("clockwise", [True, False])
def test_offboard_target_on_a_circle_points_the_acceleration_at_the_centre(clockwise):
    radius, v = 200.0, 23.0
    table = circle_table(radius, clockwise)
    kappa = table.curvature_per_m[len(table.points_m) // 4]
    assert kappa == pytest.approx((1.0 if clockwise else -1.0) / radius, rel=1e-3)
    aircraft = np.array([0.0, radius + 5.0])  # 5 m outside the circle, due east of the centre
    point, vel, acc, _ = offboard_target(table, aircraft, v, lookahead_m=10.0)
    assert np.hypot(*point) == pytest.approx(radius, abs=0.05)  # on the curve
    # 10 m of arc beyond the closest point (due east), in the direction of travel
    closest_angle = math.pi / 2
    expected = closest_angle + (10.0 / radius) * (1.0 if clockwise else -1.0)
    assert math.atan2(point[1], point[0]) == pytest.approx(expected, abs=1e-3)
    tangent = vel / np.linalg.norm(vel)
    radial = point / np.linalg.norm(point)
    assert np.linalg.norm(vel) == pytest.approx(v)
    assert abs(tangent @ radial) < 1e-3  # the velocity is along the tangent
    assert np.linalg.norm(acc) == pytest.approx(v**2 / radius, rel=2e-3)  # kappa v^2
    assert acc @ (-radial) == pytest.approx(np.linalg.norm(acc), rel=1e-6)  # at the centre
    assert abs(acc @ tangent) < 1e-3  # centripetal: perpendicular to the velocity


def test_offboard_target_on_a_straight_line_has_no_acceleration():
    n = np.linspace(0.0, 1000.0, 101)
    table = PathTable.from_points(np.column_stack([n, np.zeros_like(n)]))
    point, vel, acc, _ = offboard_target(table, np.array([100.0, 30.0]), 20.0, 2.0)
    assert point == pytest.approx([102.0, 0.0]) and vel == pytest.approx([20.0, 0.0])
    assert acc == pytest.approx([0.0, 0.0], abs=1e-9)


def state_at(north, east, vn, ve, t_s=5.0, origin=ORIGIN, alt_up=120.0):
    lat, lon, alt = ned_to_geodetic(north, east, -alt_up, origin)
    return VehicleState(
        time_s=t_s, north_m=north, east_m=east, down_m=-alt_up, vn_m_s=vn, ve_m_s=ve,
        vd_m_s=0.0, roll_rad=0.0, pitch_rad=0.0, yaw_rad=math.atan2(ve, vn),
        airspeed_m_s=23.0, lat_deg=float(lat), lon_deg=float(lon), alt_amsl_m=float(alt),
        relative_alt_m=alt_up, origin=origin, origin_source="home",
    )  # fmt: skip


def test_offboard_stream_encodes_position_velocity_acceleration_and_the_type_mask():
    radius, v = 150.0, 20.0
    table = circle_table(radius, clockwise=True)
    stream = SetpointStream(SetpointConfig(scheme="offboard", rate_hz=10.0), GuidanceParams())
    # on the circle due east of the centre, flying clockwise there: due south
    st = state_at(0.0, radius, -v, 0.0, t_s=42.125)
    home_alt = ORIGIN.alt_amsl_m - 10.0  # home 10 m below the origin
    target = stream.make(table, st, 120.0, home_alt, 42.125)
    assert isinstance(target, PositionTarget) and target.time_boot_ms == 42125
    msg = encode.command(target, 1, 1)
    assert msg.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"
    assert msg.coordinate_frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert msg.type_mask == 1024 | 2048  # yaw and yaw rate ignored, everything else used
    assert msg.time_boot_ms == 42125 and (msg.target_system, msg.target_component) == (1, 1)
    assert msg.alt == pytest.approx(130.0)  # above home
    n, e, _ = geodetic_to_ned(msg.lat_int * 1e-7, msg.lon_int * 1e-7, ORIGIN.alt_amsl_m, ORIGIN)
    lookahead = v * (0.5 / 10.0 + 0.05 + 0.9)  # 20 m of arc ahead
    angle = math.pi / 2 + lookahead / radius
    assert (n, e) == pytest.approx((radius * math.cos(angle), radius * math.sin(angle)), abs=0.02)
    speed = math.hypot(msg.vx, msg.vy)
    assert speed == pytest.approx(v, rel=1e-6) and msg.vz == 0.0 and msg.afz == 0.0
    assert msg.vx == pytest.approx(-v, abs=0.3)  # heading south, a little west
    accel = np.array([msg.afx, msg.afy])
    assert np.linalg.norm(accel) == pytest.approx(v**2 / radius, rel=2e-3)
    to_centre = -np.array([n, e]) / radius
    assert accel @ to_centre == pytest.approx(np.linalg.norm(accel), rel=1e-4)
    # rate: 10 Hz of vehicle time
    assert stream.make(table, st, 120.0, home_alt, 42.175) is None
    assert stream.make(table, st, 120.0, home_alt, 42.225) is not None


def test_offboard_encoding_refuses_non_finite_values():
    bad = PositionTarget(47.0, 8.0, 100.0, float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="vn_m_s must be finite"):
        encode.command(bad, 1, 1)


# -- missions without home -------------------------------------------------------------------
def wp_item(seq, n, e):
    lat, lon, _ = ned_to_geodetic(n, e, 0.0, ORIGIN)
    return MissionItem(seq=seq, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                       command=mavlink.MAV_CMD_NAV_WAYPOINT, current=0, autocontinue=1,
                       param1=0.0, param2=0.0, param3=0.0, param4=0.0,
                       x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=100.0)  # fmt: skip


def test_a_px4_mission_has_no_home_item_every_item_is_a_waypoint():
    mission = Mission(tuple(wp_item(i, 500.0 * (i + 1), 0.0) for i in range(3)))
    px4_plan = plan_from_mission(mission, ORIGIN, ORIGIN.alt_amsl_m, home_item=False)
    assert [round(w.north_m) for w in px4_plan.waypoints] == [500, 1000, 1500]
    ardupilot_plan = plan_from_mission(mission, ORIGIN, ORIGIN.alt_amsl_m)
    assert [round(w.north_m) for w in ardupilot_plan.waypoints] == [1000, 1500]


def test_failsafe_text_names_the_timeout_and_action():
    text = px4_failsafe_text({"COM_OF_LOSS_T": 2.0, "COM_OBL_RC_ACT": 5.0})
    assert text == "PX4 offboard-loss failsafe: after 2 s without setpoints -> Hold"
    assert "COM_OBL_RC_ACT not readable" in px4_failsafe_text({})


# -- the runner against a PX4 stand-in -------------------------------------------------------
class FakePx4(FakeVehicle):
    """FakeVehicle speaking PX4: its HEARTBEAT says MAV_AUTOPILOT_PX4 with packed main/sub
    modes; DO_SET_MODE(main, sub) is accepted, OFFBOARD only once offboard setpoints have come
    for 1 s (else DENIED, as PX4's commander); it records the setpoints it got."""

    def __init__(self, port, mode=MISSION):
        super().__init__(port, mode=mode)
        self.first_setpoint_ms = None

    def _react(self, msg) -> None:
        kind = msg.get_type()
        if kind == "SET_POSITION_TARGET_GLOBAL_INT":
            if self.first_setpoint_ms is None:
                self.first_setpoint_ms = self.t_ms
        elif kind == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_DO_SET_MODE:
            wanted = px4_custom_mode(PX4_MODES["OFFBOARD"]) if int(msg.param2) == 6 else None
            mode = wanted or (int(msg.param2) << 16 | int(msg.param3) << 24)
            ok = wanted is None or (
                self.first_setpoint_ms is not None and self.t_ms - self.first_setpoint_ms >= 1000
            )
            if ok:
                self.mode = mode
            self._ack(msg.command, mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_DENIED)
        else:
            super()._react(msg)

    def step_ms(self, dt_ms: int = 25) -> None:
        self._read_companion()
        self.t_ms += dt_ms
        self.north_m += 23.0 * dt_ms * 1e-3
        if self.t_ms % 250 == 0:
            self.port.inbox += self.ap.pack(px4_heartbeat(self.mode))
        if self.t_ms % 100 == 0:
            self.ap_position()

    def ap_position(self):
        lat = self.lat0 + int(round(self.north_m / 111_000.0 * 1e7))
        self.port.inbox += self.ap.pack(
            mavlink.MAVLink_global_position_int_message(
                self.t_ms, lat, self.lon0, 970000, 120000, 2300, 0, 0, 0
            )
        )


def px4_runner(takeover=True, on_complete="loiter", goal_n=3000.0):
    clock = ManualClock(0.0)
    port = MemoryPort()
    link = Link(lambda: port, clock=clock, wall_clock=clock)
    vehicle = FakePx4(port)
    cfg = FlyConfig(
        setpoints=SetpointConfig(scheme="offboard", rate_hz=10.0),
        takeover=TakeoverConfig(takeover=takeover, on_complete=on_complete),
        autopilot="px4",
    )
    plan = FlightPlan((Waypoint(goal_n, 0.0, None, 50.0, 120.0),), (), ORIGIN, "test")
    setup = start_up_by_hand(link, clock, vehicle, cfg, plan)
    runner = Runner(setup, StraightPlanner(goal_n), status_out=None, worker=InlineWorker())
    return clock, vehicle, runner


def fly(clock, vehicle, runner, seconds, on_tick=None):
    for _ in range(int(round(seconds / 0.025))):
        vehicle.step_ms()
        clock.advance(0.025)
        runner.step()
        if on_tick:
            on_tick(vehicle.t_ms)


def offboard_times(vehicle):
    return np.array([t for t, _ in vehicle.sent_of("SET_POSITION_TARGET_GLOBAL_INT")]) * 1e-3


def test_runner_on_px4_streams_then_switches_to_offboard_at_10_hz():
    clock, vehicle, runner = px4_runner()
    fly(clock, vehicle, runner, 6.0)
    modes = vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE)
    sp = offboard_times(vehicle)
    assert modes and sp.size
    first_request_s = modes[0][0] * 1e-3
    assert first_request_s - sp[0] >= 1.0  # the stream ran a second before the switch
    assert (modes[0][1].param1, modes[0][1].param2, modes[0][1].param3) == (1.0, 6.0, 0.0)
    assert vehicle.mode == OFFBOARD and runner.takeover.phase is Phase.ACTIVE
    assert len(modes) == 1  # accepted at the first request
    assert runner.counters["set_mode.OFFBOARD"] == 1
    gaps = np.diff(sp)
    assert gaps.max() <= 0.1 + 1e-6 and np.median(gaps) == pytest.approx(0.1, abs=0.005)
    assert vehicle.sent_of("COMMAND_INT") == []  # no ArduPlane repositions to a PX4


def test_runner_on_px4_stops_at_once_when_a_pilot_leaves_offboard():
    clock, vehicle, runner = px4_runner()
    fly(clock, vehicle, runner, 4.0)
    assert vehicle.mode == OFFBOARD

    def pilot(t_ms):
        if t_ms == 5000:
            vehicle.mode = POSCTL

    fly(clock, vehicle, runner, 4.0, pilot)
    sp = offboard_times(vehicle)
    assert sp[sp > 5.0].size <= 3  # until the next HEARTBEAT (4 Hz) and the ticks after it
    assert sp.max() <= 5.35
    assert runner.takeover.phase is Phase.SUSPENDED
    assert len(vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE)) == 1


def test_runner_on_px4_hands_back_to_hold_with_the_stream_running_until_it_shows():
    clock, vehicle, runner = px4_runner(goal_n=120.0)
    fly(clock, vehicle, runner, 8.0)
    modes = [(m.param2, m.param3) for _, m in vehicle.sent_of("COMMAND_LONG", 176)]
    assert modes[0] == (6.0, 0.0) and modes[-1] == (4.0, 3.0)  # OFFBOARD, then HOLD
    assert vehicle.mode == HOLD and runner.done
    t_hold = [t for t, m in vehicle.sent_of("COMMAND_LONG", 176) if m.param2 == 4.0][0] * 1e-3
    sp = offboard_times(vehicle)
    assert sp.max() >= t_hold  # the stream did not stop before the hand-back was asked for


def test_px4_integer_parameters_are_read_bytewise():
    import struct

    from companion.decode import decode_param_value

    as_float = struct.unpack("<f", struct.pack("<i", 5))[0]  # PX4 puts the int's bytes there
    msg = mavlink.MAVLink_param_value_message(
        b"COM_OBL_RC_ACT", as_float, mavlink.MAV_PARAM_TYPE_INT32, 20, 3
    )
    assert decode_param_value(msg, bytewise=True).value == 5.0
    assert decode_param_value(msg).value == pytest.approx(as_float)  # ArduPilot's reading
    real = mavlink.MAVLink_param_value_message(
        b"COM_OF_LOSS_T", 2.5, mavlink.MAV_PARAM_TYPE_REAL32, 20, 4
    )
    assert decode_param_value(real, bytewise=True).value == 2.5


# -- the command line ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "extra, says",
    [
        (
            ["--autopilot", "px4", "--setpoint", "reposition"],
            "--setpoint reposition is not for px4",
        ),
        (["--autopilot", "ardupilot", "--setpoint", "offboard"], "is not for ardupilot"),
        (["--autopilot", "px4", "--setpoint-rate", "1"], "must be > 2 Hz"),
    ],
)
def test_fly_refuses_setpoints_the_autopilot_is_not_flown_with_before_connecting(
    tmp_path, capsys, extra, says
):
    from companion.cli import main
    from companion.demo.run import free_udp_port

    port = free_udp_port()
    argv = ["fly", "--connect", f"udpin:127.0.0.1:{port}", "--heartbeat-timeout", "0.5"]
    argv += ["--log-dir", str(tmp_path), *extra]
    assert main(argv) == 2
    assert says in capsys.readouterr().err


def test_fly_and_demo_help_name_the_autopilot_option(capsys):
    from companion.cli import main

    for command in ("fly", "demo"):
        with pytest.raises(SystemExit) as exc:
            main([command, "--help"])
        assert exc.value.code == 0
        out = capsys.readouterr().out
        assert "--autopilot" in out and "px4" in out


# -- a failsafe is no pilot's choice -----------------------------------------------------------
def test_px4_offboard_loss_failsafe_makes_an_active_companion_stream_again():
    tk = Takeover(TakeoverConfig(takeover=True), PX4_RULES)
    tk.observe_mode(OFFBOARD, 0.0)
    assert tk.step(0.0).command
    tk.observe_mode(RTL, 5.0, failsafe=True)  # e.g. a link outage longer than COM_OF_LOSS_T
    assert tk.phase is Phase.WAITING and tk.transitions[-1][2] == "failsafe: RTL"
    steps = run_steps(tk, 5.0, 7.0)
    assert all(d.command for _, d in steps)  # the stream resumes at once
    asked = [t for t, d in steps if d.request_mode is not None]
    assert asked[0] == pytest.approx(6.1)  # and OFFBOARD is asked for after its second
    tk.observe_mode(OFFBOARD, 7.1)
    assert tk.phase is Phase.ACTIVE


def test_px4_a_pilot_taking_over_from_the_failsafe_suspends_the_companion():
    tk = Takeover(TakeoverConfig(takeover=True), PX4_RULES)
    tk.observe_mode(OFFBOARD, 0.0)
    tk.observe_mode(RTL, 5.0, failsafe=True)
    tk.observe_mode(RTL, 5.25, failsafe=True)  # still in the failsafe: still waiting
    assert tk.phase is Phase.WAITING
    tk.observe_mode(HOLD, 6.0)  # a GCS selects HOLD: no failsafe reported any more
    assert tk.phase is Phase.SUSPENDED
    for _, d in run_steps(tk, 6.0, 9.0):
        assert not d.command and d.request_mode is None


def test_px4_failsafe_heartbeat_decodes_and_ardupilot_ignores_the_flag():
    hb = px4_heartbeat(RTL)
    hb.system_status = mavlink.MAV_STATE_CRITICAL
    assert decode_heartbeat(hb).in_failsafe
    assert not decode_heartbeat(px4_heartbeat(RTL)).in_failsafe
    tk = Takeover(TakeoverConfig(takeover=True))  # ArduPlane: every change away suspends
    tk.observe_mode(15, 0.0)
    tk.observe_mode(11, 1.0, failsafe=True)
    assert tk.phase is Phase.SUSPENDED
