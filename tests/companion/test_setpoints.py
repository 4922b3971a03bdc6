"""Setpoint schemes: the carrot follows the field's streamline (on the path when on it,
converging when off it, the end point at the end), the steady vehicle-time rate, and the
course scheme."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion import encode
from companion.commands import CourseCommand, Reposition
from companion.guidance.vector_field import GuidanceParams, PathTable
from companion.setpoints import SetpointConfig, SetpointStream, field_course, lead_angle_rad
from companion.state import VehicleState
from mission.frames import GeoOrigin, geodetic_to_ned
from tests.companion.guidance.paths import hairpin

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
PARAMS = GuidanceParams(airspeed_m_s=23.0, kappa_max_per_m=0.01)


def straight(length=3000.0):
    n = np.linspace(0.0, length, 301)
    return PathTable.from_points(np.column_stack([n, np.zeros_like(n)]))


def arc(radius=300.0):
    a = np.linspace(0.0, math.pi, 400)
    return PathTable.from_points(np.column_stack([radius * np.sin(a), radius - radius * np.cos(a)]))


def state(n=0.0, e=0.0, t=0.0):
    """Flying north at 23 m/s, 120 m above the origin."""
    return VehicleState(t, n, e, -120.0, 23.0, 0.0, yaw_rad=0.0, airspeed_m_s=23.0, origin=ORIGIN)


def test_field_course_on_a_straight_path_and_converging_when_off_it():
    psi, rate, _ = field_course(straight(), [100.0, 0.0], 0.0, PARAMS, 0.5)
    assert psi == pytest.approx(0.0, abs=1e-9) and rate == pytest.approx(0.0, abs=1e-9)
    psi, _, _ = field_course(straight(), [100.0, 80.0], 0.0, PARAMS, 0.5)
    assert -math.pi / 2 < psi < -0.1  # back towards the path (west), still going north


def test_field_course_rate_on_a_circle_is_v_over_r():
    table = arc(300.0)
    p = table.points_m[100]
    course = math.atan2(*table.tangents[100][::-1])
    _, rate, _ = field_course(table, p, course, PARAMS, 0.5)
    # moving straight along the tangent leaves the circle slightly: the field turns a bit more
    assert rate == pytest.approx(23.0 / 300.0, rel=0.08)


def test_lead_angle_matches_the_l1_capture_law():
    # a = K sin(nu) with K = 4 pi z v / T must equal v * rate
    rate, period, damping, v = 0.2, 17.0, 0.75, 23.0
    nu = lead_angle_rad(rate, period, damping)
    assert 4 * math.pi * damping * v / period * math.sin(nu) == pytest.approx(v * rate)
    assert lead_angle_rad(-rate, period, damping) == pytest.approx(-nu)
    assert abs(lead_angle_rad(10.0, period, damping)) < math.radians(71)


def test_min_carrot_distance_keeps_l1_in_capture():
    cfg = SetpointConfig(l1_period_s=20.0, l1_damping=0.75, loiter_radius_m=120.0)
    d = cfg.min_carrot_distance_m(23.0)
    omega = 2 * math.pi / 20.0
    k = 4 * math.pi * 0.75 * 23.0 / 20.0
    # circle-mode demand at the worst inbound speed still exceeds the largest capture demand
    assert (d - 120.0) * omega**2 - 2 * 0.75 * omega * 23.0 > k
    assert SetpointConfig(loiter_radius_m=60.0).min_carrot_distance_m(23.0) < d


def test_stream_rate_is_steady_on_vehicle_time_and_resyncs_after_gap():
    sp = SetpointStream(SetpointConfig(rate_hz=5.0), PARAMS)
    table = straight()
    sent = [
        t
        for t in np.round(np.arange(0.0, 2.0, 0.1), 6)
        if sp.make(table, state(t=t), 120.0, 850.0, t) is not None
    ]
    np.testing.assert_allclose(sent, [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8])
    assert sp.make(table, state(), 120.0, 850.0, 5.0) is not None  # after a gap: one, no burst
    assert sp.make(table, state(), 120.0, 850.0, 5.1) is None
    assert sp.make(table, state(), 120.0, 850.0, 5.2) is not None


def test_reposition_carrot_on_the_field_bearing_with_turn_lead():
    cfg = SetpointConfig(carrot_distance_m=400.0, l1_period_s=17.0, loiter_radius_m=60.0)
    sp = SetpointStream(cfg, PARAMS)
    value = sp.make(straight(), state(n=100.0, e=0.0), 120.0, 840.0, 0.0)
    assert isinstance(value, Reposition) and value.above_home
    assert value.alt_m == pytest.approx(130.0, abs=1e-9)
    msg = encode.command(value, 1, 1)
    assert msg.command == mavlink.MAV_CMD_DO_REPOSITION
    assert msg.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    n, e, _ = geodetic_to_ned(msg.x * 1e-7, msg.y * 1e-7, 970.0, ORIGIN)
    assert (float(n), float(e)) == pytest.approx((500.0, 0.0), abs=0.05)  # straight ahead
    assert msg.z == pytest.approx(130.0, abs=1e-9)  # 970 m AMSL, home at 840 m
    table = arc(300.0)
    p = table.points_m[100]
    course = math.atan2(*table.tangents[100][::-1])
    st = replace(
        state(n=p[0], e=p[1]), vn_m_s=23.0 * math.cos(course), ve_m_s=23.0 * math.sin(course)
    )
    sp.make(table, st, 120.0, 840.0, 1.0)
    lead = sp.last_bearing_rad - sp.last_course_rad
    assert lead == pytest.approx(lead_angle_rad(23.0 / 300.0, 17.0, 0.75), rel=0.1)
    assert lead > 0  # the arc turns right (clockwise)


def test_reposition_without_home_is_amsl():
    sp = SetpointStream(SetpointConfig(), PARAMS)
    value = sp.make(straight(), state(n=100.0), 120.0, None, 0.0)
    assert isinstance(value, Reposition) and not value.above_home
    msg = encode.command(value, 1, 1)
    assert msg.frame == mavlink.MAV_FRAME_GLOBAL_INT and msg.z == pytest.approx(970.0)


def test_course_scheme_sends_the_field_course():
    sp = SetpointStream(SetpointConfig(scheme="course"), PARAMS)
    value = sp.make(straight(), state(n=100.0, e=-200.0), 120.0, 850.0, 0.0)
    assert isinstance(value, CourseCommand)
    msg = encode.command(value, 1, 1)
    assert msg.command == mavlink.MAV_CMD_GUIDED_CHANGE_HEADING and msg.param1 == 0.0
    assert 0.0 < msg.param2 < 90.0  # converging towards the path (east) while heading north
    assert msg.param3 == pytest.approx(23.0**2 * 0.01)


def test_bearing_error_is_bounded_by_the_turn_limit():
    cfg = SetpointConfig(carrot_distance_m=400.0, l1_period_s=20.0)
    sp = SetpointStream(cfg, PARAMS)
    # flying south, the path goes north: the field asks for a U-turn
    st = replace(state(n=100.0), vn_m_s=-23.0)
    sp.make(straight(), st, 120.0, 840.0, 0.0)
    error = (sp.last_bearing_rad - math.pi + math.pi) % (2 * math.pi) - math.pi
    nu_max = cfg.max_bearing_error_rad(23.0, 0.01)
    assert abs(error) == pytest.approx(nu_max)
    k = 4 * math.pi * 0.75 * 23.0 / 20.0
    assert k * math.sin(nu_max) == pytest.approx(0.9 * 23.0**2 * 0.01)  # the default margin
    full = replace(cfg, turn_demand_fraction=1.0).max_bearing_error_rad(23.0, 0.01)
    assert k * math.sin(full) == pytest.approx(23.0**2 * 0.01)


def test_bearing_bound_uses_the_ground_speed():
    cfg = SetpointConfig(carrot_distance_m=400.0, l1_period_s=20.0)
    sp = SetpointStream(cfg, PARAMS)
    # a 5 m/s headwind: 18 m/s over the ground, so the same bearing error turns tighter
    st = replace(state(n=100.0), vn_m_s=-18.0)
    sp.make(straight(), st, 120.0, 840.0, 0.0)
    error = (sp.last_bearing_rad - math.pi + math.pi) % (2 * math.pi) - math.pi
    assert abs(error) == pytest.approx(cfg.max_bearing_error_rad(18.0, 0.01))
    assert abs(error) < cfg.max_bearing_error_rad(23.0, 0.01)


def _turning(course_rad, t):
    """Flying at 23 m/s on the course ``course_rad``, 100 m north of the origin."""
    return replace(
        state(n=100.0, t=t), vn_m_s=23.0 * math.cos(course_rad), ve_m_s=23.0 * math.sin(course_rad)
    )


def _bearing_error(sp, course_rad):
    return (sp.last_bearing_rad - course_rad + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_turn_flown_beyond_the_allowance_cuts_the_demand_that_way(side):
    cfg = SetpointConfig(carrot_distance_m=400.0, l1_period_s=20.0)
    allowance = 0.9 * 23.0**2 * 0.01
    omega = side * 1.3 * allowance / 23.0  # the track turns 30 % harder than allowed
    k = 4 * math.pi * 0.75 * 23.0 / 20.0
    # the path asks a U-turn towards ``side``: the bearing error sits on its bound
    path = PathTable.from_points(np.array([[100.0, 0.0], [100.0, side * 1.0], [0.0, side * 400.0]]))
    sp = SetpointStream(cfg, PARAMS)
    sp.make(path, _turning(0.0, 0.0), 120.0, 840.0, 0.0)
    assert sp.flown_lateral_accel_m_s2 is None  # nothing to difference yet
    assert abs(_bearing_error(sp, 0.0)) == pytest.approx(cfg.max_bearing_error_rad(23.0, 0.01))
    c1 = omega * 0.2
    sp.make(path, _turning(c1, 0.2), 120.0, 840.0, 0.2)
    assert sp.flown_lateral_accel_m_s2 == pytest.approx(side * 1.3 * allowance)
    cut = allowance - 2.0 * 0.3 * allowance  # G = 2 times the excess
    assert side * _bearing_error(sp, c1) == pytest.approx(math.asin(cut / k))
    # the other way keeps the whole bound (the excess is the turn's own)
    away = PathTable.from_points(np.array([[100.0, 0.0], [100.0, -side], [0.0, -side * 400.0]]))
    sp2 = SetpointStream(cfg, PARAMS)
    sp2.make(away, _turning(0.0, 0.0), 120.0, 840.0, 0.0)
    sp2.make(away, _turning(c1, 0.2), 120.0, 840.0, 0.2)
    assert -side * _bearing_error(sp2, c1) == pytest.approx(cfg.max_bearing_error_rad(23.0, 0.01))
    # G = 0: no cut
    sp3 = SetpointStream(replace(cfg, flown_turn_gain=0.0), PARAMS)
    sp3.make(path, _turning(0.0, 0.0), 120.0, 840.0, 0.0)
    sp3.make(path, _turning(c1, 0.2), 120.0, 840.0, 0.2)
    assert side * _bearing_error(sp3, c1) == pytest.approx(cfg.max_bearing_error_rad(23.0, 0.01))


def test_a_turn_within_the_allowance_or_after_a_gap_is_not_cut():
    cfg = SetpointConfig(carrot_distance_m=400.0, l1_period_s=20.0)
    allowance = 0.9 * 23.0**2 * 0.01
    path = PathTable.from_points(np.array([[100.0, 0.0], [100.0, 1.0], [0.0, 400.0]]))
    nu_max = cfg.max_bearing_error_rad(23.0, 0.01)
    sp = SetpointStream(cfg, PARAMS)
    sp.make(path, _turning(0.0, 0.0), 120.0, 840.0, 0.0)
    c1 = 0.95 * allowance / 23.0 * 0.2
    sp.make(path, _turning(c1, 0.2), 120.0, 840.0, 0.2)
    assert _bearing_error(sp, c1) == pytest.approx(nu_max)
    # 3 s later (a pause): the course change is no turn rate
    c2 = c1 + 1.0
    sp.make(path, _turning(c2, 3.2), 120.0, 840.0, 3.2)
    assert sp.flown_lateral_accel_m_s2 is None
    assert _bearing_error(sp, c2) == pytest.approx(nu_max)


def test_flown_turn_gain_validated():
    with pytest.raises(ValueError, match="flown_turn_gain"):
        SetpointConfig(flown_turn_gain=-1.0)


def test_turn_demand_fraction_validated():
    with pytest.raises(ValueError, match="turn_demand_fraction"):
        SetpointConfig(turn_demand_fraction=1.2)


def test_bad_scheme_rejected():
    with pytest.raises(ValueError, match="scheme"):
        SetpointConfig(scheme="attitude")


@pytest.mark.parametrize("scheme", ["course", "reposition", "offboard"])
def test_a_new_path_is_followed_from_its_start_in_every_scheme(scheme):
    # 130 m east of the start, 110 m from the loop's way back (the globally closest point)
    sp = SetpointStream(SetpointConfig(scheme=scheme), PARAMS)
    table, st = hairpin(), state(n=2.0, e=130.0)
    sp.make(table, st, 120.0, 850.0, 0.0)
    if scheme == "offboard":
        target = sp.last_target
        north, east, _ = geodetic_to_ned(target.lat_deg, target.lon_deg, 0.0, ORIGIN)
        assert east < 20.0 and north > 0.0  # ahead on the way out, not on the way back
    else:
        assert -math.pi / 2 < sp.last_course_rad < 0.0  # north-west onto the start
    _, _, index = field_course(table, [2.0, 130.0], 0.0, PARAMS, 0.5)  # no hint: global
    assert table.arc_m[index] > 900.0  # what the stream would have followed
    # on the same table the search goes on from the last command's segment
    st2 = replace(st, north_m=40.0, east_m=60.0, time_s=2.0)
    sp.make(table, st2, 120.0, 850.0, 2.0)
    assert sp._hint[0] is table and table.arc_m[sp._hint[1]] < 100.0
