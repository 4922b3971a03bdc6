"""fdm.autopilot mode logic, flown by a private point-mass stand-in (no JSBSim) and the real
L1 navigator, on a manual (sim) clock."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fdm.aircraft import AircraftState
from fdm.autopilot import AUTO, CIRCLE, GUIDED, LOITER, MANUAL, RTL, Autopilot, GuidedTarget, Slew
from fdm.mission_runner import Target
from fdm.navigation import Loiter, Manual, Navigator, NavParams
from fdm.params import ParamStore
from mission.frames import GeoOrigin, ned_to_geodetic
from mission.items import MissionItem

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
G = 9.80665
DT = 0.1  # 10 Hz: the mode logic and L1 law are rate-agnostic; keeps the tests fast


class PointMass:
    """Coordinated-turn kinematics: bank -> turn rate, first-order altitude and speed."""

    def __init__(self, north=0.0, east=0.0, alt=120.0, course=0.0, speed=23.0):
        self.n, self.e, self.alt, self.course, self.speed = north, east, alt, course, speed
        self.roll = 0.0
        self.t = 0.0

    def state(self) -> AircraftState:
        vn, ve = self.speed * math.cos(self.course), self.speed * math.sin(self.course)
        return AircraftState(
            t_s=self.t, north_m=self.n, east_m=self.e, down_m=-self.alt, vn_m_s=vn, ve_m_s=ve,
            vd_m_s=0.0, roll_rad=self.roll, pitch_rad=0.0, yaw_rad=self.course, p_rad_s=0.0,
            q_rad_s=0.0, r_rad_s=0.0, airspeed_m_s=self.speed, groundspeed_m_s=self.speed,
            course_rad=self.course, lat_deg=0.0, lon_deg=0.0, alt_amsl_m=850.0 + self.alt,
            climb_m_s=0.0, throttle=0.5,
        )  # fmt: skip

    def step(self, roll, alt_target, speed_target):
        self.roll += max(-0.6 * DT * 2, min(0.6 * DT * 2, roll - self.roll))
        self.course += G * math.tan(self.roll) / self.speed * DT
        self.course = math.atan2(math.sin(self.course), math.cos(self.course))
        self.n += self.speed * math.cos(self.course) * DT
        self.e += self.speed * math.sin(self.course) * DT
        self.alt += max(-3 * DT, min(3 * DT, (alt_target - self.alt) * 0.2 * DT * 5))
        self.speed += max(-DT, min(DT, speed_target - self.speed))
        self.t += DT


def fly(ap: Autopilot, plane: PointMass, nav: Navigator, seconds: float, until=None):
    events = []
    for _ in range(int(seconds / DT)):
        st = plane.state()
        d = ap.update(st)
        roll = nav.fly(st, d)
        plane.step(roll, d.altitude_m, d.airspeed_m_s)
        events.extend(ap.drain_events())
        if until is not None and until(ap, plane):
            break
    return events


def wp(seq, north, east, alt=120.0, command=mavlink.MAV_CMD_NAV_WAYPOINT, **kw):
    lat, lon, _ = ned_to_geodetic(north, east, 0.0, ORIGIN)
    return MissionItem(
        seq=seq,
        frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        command=command,
        x=int(round(float(lat) * 1e7)),
        y=int(round(float(lon) * 1e7)),
        z=alt,
        **kw,
    )


def home_item():
    return MissionItem(seq=0, frame=0, command=16, x=-198700000, y=-439600000, z=850.0)


SQUARE = (home_item(), wp(1, 1000, 0), wp(2, 1000, 1000), wp(3, 0, 1000), wp(4, 0, 0))


def make(mode=AUTO, mission=SQUARE, **params):
    store = ParamStore(overrides=params or None)
    ap = Autopilot(ORIGIN, store, mode=mode, mission=mission)
    nav = Navigator(NavParams(wp_radius_m=store.get("WP_RADIUS")))
    return ap, PointMass(), nav


def test_auto_flies_every_waypoint_in_order_then_rtl():
    ap, plane, nav = make()
    events = fly(ap, plane, nav, 400.0, until=lambda a, p: a.mode == RTL)
    reached = [e.seq for e in events if e.kind == "item_reached"]
    assert reached == [1, 2, 3, 4]
    currents = [e.seq for e in events if e.kind == "mission_current"]
    assert currents[:4] == [1, 2, 3, 4]
    texts = [e.text for e in events if e.kind == "statustext"]
    assert "Mission complete, changing mode to RTL" in texts
    assert any(t.startswith("Reached waypoint #3") for t in texts)
    assert ap.mode == RTL
    assert ap.mission_state == mavlink.MISSION_STATE_COMPLETE


def test_waypoint_reached_within_wp_radius_each_time():
    ap, plane, nav = make(WP_RADIUS=60)
    closest = {}

    def track(a, p):
        if a.mode == AUTO and a.mission.target is not None:
            t = a.mission.target
            d = math.hypot(t.north_m - p.n, t.east_m - p.e)
            closest[a.mission_seq] = min(closest.get(a.mission_seq, math.inf), d)
        return a.mode == RTL

    events = fly(ap, plane, nav, 400.0, until=track)
    assert [e.seq for e in events if e.kind == "item_reached"] == [1, 2, 3, 4]
    assert all(d <= 60.0 + 1.0 for d in closest.values()), closest


def test_param2_acceptance_radius_overrides_wp_radius():
    mission = (home_item(), wp(1, 2000, 0, param2=400.0), wp(2, 4000, 0))
    ap, plane, nav = make(mission=mission)
    fly(ap, plane, nav, 200.0, until=lambda a, p: a.mission_seq == 2)
    assert ap.mission_seq == 2
    assert 1550 <= plane.n <= 1650  # switched 400 m early (one 10 Hz step of slack)


def test_auto_refused_without_mission_and_start_falls_back_to_loiter():
    ap, plane, nav = make(mission=(home_item(),))
    fly(ap, plane, nav, 1.0)
    assert ap.mode == LOITER
    assert not ap.set_mode(AUTO)
    assert not ap.start_mission()


def test_do_jump_repeats_then_continues():
    mission = (
        home_item(),
        wp(1, 800, 0),
        wp(2, 800, 800),
        MissionItem(seq=3, frame=2, command=mavlink.MAV_CMD_DO_JUMP, param1=1, param2=1),
        wp(4, 0, 800),
    )
    ap, plane, nav = make(mission=mission)
    events = fly(ap, plane, nav, 600.0, until=lambda a, p: a.mode == RTL)
    assert [e.seq for e in events if e.kind == "item_reached"] == [1, 2, 1, 2, 4]


def test_loiter_unlimited_circles_its_point_forever():
    mission = (
        home_item(),
        wp(1, 600, 0, command=mavlink.MAV_CMD_NAV_LOITER_UNLIM, param3=150.0),
    )
    ap, plane, nav = make(mission=mission)
    fly(ap, plane, nav, 120.0)
    radii = []
    for _ in range(20):
        fly(ap, plane, nav, 3.0)
        radii.append(math.hypot(plane.n - 600, plane.e))
    assert ap.mode == AUTO and ap.mission_seq == 1
    assert all(abs(r - 150) < 15 for r in radii), radii


def test_set_current_restarts_at_item_and_rejects_out_of_range():
    ap, plane, nav = make()
    fly(ap, plane, nav, 1.0)
    assert ap.set_current(3)
    assert ap.mission_seq == 3
    assert not ap.set_current(9)
    events = fly(ap, plane, nav, 300.0, until=lambda a, p: a.mission_seq == 4)
    assert [e.seq for e in events if e.kind == "item_reached"][0] == 3


def test_new_mission_while_in_auto_is_followed():
    ap, plane, nav = make()
    fly(ap, plane, nav, 5.0)
    ap.set_mission((home_item(), wp(1, -500, -500)))
    events = fly(ap, plane, nav, 200.0, until=lambda a, p: a.mode == RTL)
    assert [e.seq for e in events if e.kind == "item_reached"] == [1]


def test_guided_reposition_then_loiter_at_wp_loiter_rad():
    ap, plane, nav = make(mode=GUIDED, WP_LOITER_RAD=150)
    fly(ap, plane, nav, 1.0)
    ap.guided_reposition(1500.0, 500.0, 150.0)
    fly(ap, plane, nav, 200.0)
    radii = []
    for _ in range(30):
        fly(ap, plane, nav, 2.0)
        radii.append(math.hypot(plane.n - 1500, plane.e - 500))
    assert ap.mode == GUIDED
    assert all(abs(r - 150) < 15 for r in radii), radii
    assert abs(plane.alt - 150) < 2


def test_guided_heading_has_no_timeout():
    ap, plane, nav = make(mode=GUIDED)
    fly(ap, plane, nav, 1.0)
    ap.guided_heading(math.radians(90.0), math.inf)
    fly(ap, plane, nav, 300.0)
    assert abs(math.degrees(plane.course) - 90.0) < 2.0
    assert ap.mode == GUIDED


def test_entering_guided_loiters_where_it_is():
    ap, plane, nav = make(mode=AUTO)
    fly(ap, plane, nav, 10.0)
    here = (plane.n, plane.e)
    assert ap.set_mode(GUIDED)
    fly(ap, plane, nav, 120.0)
    assert math.hypot(plane.n - here[0], plane.e - here[1]) < 2.5 * ap.loiter_radius_m()


def test_rtl_goes_home_at_rtl_altitude():
    ap, plane, nav = make(mode=AUTO, RTL_ALTITUDE=80)
    fly(ap, plane, nav, 40.0)
    assert ap.set_mode(RTL)
    fly(ap, plane, nav, 200.0)
    assert math.hypot(plane.n, plane.e) < ap.loiter_radius_m() * 1.3
    assert abs(plane.alt - 80.0) < 3.0


def test_circle_banks_at_a_third_of_roll_limit():
    ap, plane, nav = make(mode=CIRCLE, ROLL_LIMIT_DEG=45)
    fly(ap, plane, nav, 10.0)
    assert math.degrees(plane.roll) == pytest.approx(15.0, abs=0.5)


def test_disarm_in_flight_needs_force():
    ap, plane, nav = make()
    assert not ap.disarm()
    assert ap.armed
    assert ap.disarm(21196.0)
    assert not ap.armed
    assert ap.arm() and ap.armed


def test_unknown_mode_rejected_and_manual_centres_sticks():
    ap, plane, nav = make()
    fly(ap, plane, nav, 1.0)
    assert not ap.set_mode(99)
    assert ap.set_mode(MANUAL)
    assert isinstance(ap.update(plane.state()), Manual)


def test_gcs_failsafe_switches_to_rtl_once_after_timeout():
    ap, plane, nav = make(FS_GCS_ENABL=1, FS_LONG_TIMEOUT=5)
    fly(ap, plane, nav, 1.0)
    ap.heartbeat_from(255, plane.t)
    fly(ap, plane, nav, 4.0)
    assert ap.mode == AUTO
    fly(ap, plane, nav, 2.0)
    assert ap.mode == RTL and ap.failsafe
    ap.heartbeat_from(255, plane.t)
    assert not ap.failsafe


def test_no_failsafe_when_disabled_or_never_heard():
    ap, plane, nav = make(FS_GCS_ENABL=0)
    ap.heartbeat_from(255, 0.0)
    fly(ap, plane, nav, 30.0)
    assert ap.mode == AUTO


def test_same_inputs_same_outputs():
    runs = []
    for _ in range(2):
        ap, plane, nav = make()
        fly(ap, plane, nav, 150.0)
        runs.append((plane.n, plane.e, ap.mission_seq))
    assert runs[0] == runs[1]


def test_loiter_time_turns_and_change_speed_items():
    mission = (
        home_item(),
        MissionItem(seq=1, frame=2, command=mavlink.MAV_CMD_DO_CHANGE_SPEED, param2=27.0),
        wp(2, 500, 0, command=mavlink.MAV_CMD_NAV_LOITER_TIME, param1=30.0, param3=100.0),
        wp(3, 500, 800, command=mavlink.MAV_CMD_NAV_LOITER_TURNS, param1=2.0, param3=-100.0),
        wp(4, 0, 0),
    )
    ap, plane, nav = make(mission=mission)
    events = fly(ap, plane, nav, 900.0, until=lambda a, p: a.mode == RTL)
    times = {e.seq: e.t_s for e in events if e.kind == "item_reached"}
    assert [e.seq for e in events if e.kind == "item_reached"] == [2, 3, 4]
    assert ap.cruise_airspeed_m_s() == 27.0
    assert plane.speed == pytest.approx(27.0, abs=0.5)
    # two counter-clockwise turns of r = 100 m at 27 m/s take at least 2 * 2 pi r / v
    assert times[3] - times[2] >= 2 * 2 * math.pi * 100 / 27.0
    assert times[2] >= 30.0


def test_guided_target_slews_step_with_sim_time_and_end_at_their_goal():
    slew = Slew(20.0, 26.0, 2.0)
    assert slew.step(5.0).value == 20.0  # first step: no time has passed yet
    assert slew.step(5.0).step(6.0).value == 22.0
    assert slew.step(5.0).step(10.0).value == 26.0  # never beyond the goal
    g = GuidedTarget(Target(0.0, 0.0, 100.0), altitude=Slew(100.0, 103.0, 1.0, 0.0))
    g = g.stepped(2.0)
    assert g.point.altitude_m == 102.0 and g.altitude is not None and g.step_t_s == 2.0
    g = g.stepped(5.0)
    assert g.point.altitude_m == 103.0 and g.altitude is None  # reached: the slew ends


def test_entering_guided_replaces_the_whole_guided_target():
    ap, plane, _ = make(mode=GUIDED)
    ap.update(plane.state())
    ap.guided_speed(26.0, 1.0)
    ap.guided_heading(math.radians(90.0), math.inf)
    ap.set_mode(LOITER)
    ap.set_mode(GUIDED)
    demand = ap.update(plane.state())
    assert isinstance(demand, Loiter)  # no heading left over
    assert demand.airspeed_m_s == ap.cruise_airspeed_m_s()  # nor the airspeed demand
