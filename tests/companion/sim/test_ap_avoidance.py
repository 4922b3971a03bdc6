"""The AP_Avoidance model against hand-computed geometry of the source's definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.sim.ap_avoidance import (
    ACTION_ASCEND_OR_DESCEND,
    ACTION_MOVE_HORIZONTALLY,
    THREAT_HIGH,
    THREAT_LOW,
    THREAT_NONE,
    ApAvoidance,
    AvoidanceParams,
    closest_approach_d_m,
    closest_approach_ne_m,
    perpendicular_unit_ne,
)

OWN = np.array([0.0, 0.0, -120.0])
OWN_V = np.array([23.0, 0.0, 0.0])


def test_closest_approach_is_the_distance_to_the_relative_motion_segment():
    # relative position own - obstacle (-1000, -100); segment (v_obs - v_own) * 30 = (-1440, 0):
    # the foot of the perpendicular (-1000, 0) lies inside it -> 100 m
    d = closest_approach_ne_m(OWN, OWN_V, (1000.0, 100.0), (-25.0, 0.0), 30)
    assert d == pytest.approx(100.0)
    # 2000 m ahead: closest approach after 41.7 s, beyond the horizon -> the segment's end
    # (-1440, 0) from (-2000, -100): hypot(560, 100)
    d = closest_approach_ne_m(OWN, OWN_V, (2000.0, 100.0), (-25.0, 0.0), 30)
    assert d == pytest.approx(math.hypot(560.0, 100.0))
    # diverging: the closest point is now
    d = closest_approach_ne_m(OWN, OWN_V, (-500.0, 0.0), (-25.0, 0.0), 30)
    assert d == pytest.approx(500.0)


def test_vertical_closest_approach_follows_the_source_cases():
    # obstacle 150 m above, not closing: the current gap
    assert closest_approach_d_m(120.0, 0.0, 270.0, 0.0, 30) == pytest.approx(150.0)
    # obstacle 150 m above sinking at 4 m/s (down rate +4): 150 - (-4) * 30 ... the source takes
    # dpd - dvd * T with dpd = +150 (alt difference) and dvd = +4 -> not the closing branch
    assert closest_approach_d_m(120.0, 0.0, 270.0, 4.0, 30) == pytest.approx(150.0)
    # obstacle 150 m above climbing at 4 m/s (down rate -4): |150 - (-4) * 30| = 270
    assert closest_approach_d_m(120.0, 0.0, 270.0, -4.0, 30) == pytest.approx(270.0)


def test_perpendicular_push_is_away_from_the_intruders_velocity_line():
    u = perpendicular_unit_ne(OWN, (1000.0, 100.0, -120.0), (-25.0, 0.0, 0.0))
    np.testing.assert_allclose(u, [0.0, -1.0])  # it passes east of us: we go west
    # on its velocity line: no direction (the action is not taken)
    assert perpendicular_unit_ne(OWN, (1000.0, 0.0, -120.0), (-25.0, 0.0, 0.0)) is None
    # a (nearly) stationary obstacle: directly away from it
    u = perpendicular_unit_ne(OWN, (300.0, 400.0, -120.0), (0.5, 0.0, 0.0))
    np.testing.assert_allclose(u, [-0.6, -0.8])


def test_threat_levels_and_the_move_horizontally_action():
    av = ApAvoidance()
    obs = [(7, np.array([1000.0, 100.0, -120.0]), np.array([-25.0, 0.0, 0.0]))]
    cmd = av.update(0.0, OWN, OWN_V, obs)
    assert cmd.threat_level == THREAT_HIGH and cmd.threat_icao == 7
    assert cmd.mode == "AVOID_ADSB" and cmd.action == ACTION_MOVE_HORIZONTALLY
    assert cmd.guided_ne_m == pytest.approx((0.0, -10000.0))  # here + 10 km west
    cmd = av.update(0.1, OWN, OWN_V, obs)  # every update while HIGH pushes it 10 km further
    assert cmd.guided_ne_m == pytest.approx((0.0, -20000.0))
    # the threat is gone: the level holds 2 s after its last change, then AUTO resumes
    cmd = av.update(1.0, OWN, OWN_V, [(7, np.array([-3000.0, 100.0, -120.0]), obs[0][2])])
    assert cmd.threat_level == THREAT_HIGH and cmd.mode == "AVOID_ADSB" and cmd.action == 0
    cmd = av.update(2.1, OWN, OWN_V, [(7, np.array([-3000.0, 100.0, -120.0]), obs[0][2])])
    assert cmd.threat_level == THREAT_NONE and cmd.mode == "AUTO" and cmd.resumed


def test_warn_and_vertical_levels():
    av = ApAvoidance()
    far = [(1, np.array([2000.0, 100.0, -120.0]), np.array([-25.0, 0.0, 0.0]))]
    assert av.update(0.0, OWN, OWN_V, far).threat_level == THREAT_LOW  # 569 m < 1000 m
    av = ApAvoidance()
    above = [(1, np.array([1000.0, 100.0, -270.0]), np.array([-25.0, 0.0, 0.0]))]
    cmd = av.update(0.0, OWN, OWN_V, above)  # 150 m above: inside W_DIST_Z, outside F_DIST_Z
    assert cmd.threat_level == THREAT_LOW and cmd.mode == "AUTO"
    av = ApAvoidance()
    high = [(1, np.array([1000.0, 100.0, -500.0]), np.array([-25.0, 0.0, 0.0]))]
    assert av.update(0.0, OWN, OWN_V, high).threat_level == THREAT_NONE  # 380 m > 300 m


def test_report_only_default_flies_nothing_and_stale_reports_age_out():
    av = ApAvoidance(AvoidanceParams(fail_action=1))  # AVD_F_ACTION's default: report
    obs = [(7, np.array([1000.0, 100.0, -120.0]), np.array([-25.0, 0.0, 0.0]))]
    cmd = av.update(0.0, OWN, OWN_V, obs)
    assert cmd.threat_level == THREAT_HIGH and cmd.mode == "AUTO" and cmd.action == 0
    av = ApAvoidance()
    av.update(0.0, OWN, OWN_V, obs)
    assert av.update(4.9, OWN, OWN_V, []).threat_level == THREAT_HIGH  # heard 4.9 s ago
    assert av.update(5.2, OWN, OWN_V, []).threat_level == THREAT_NONE  # older than 5 s


def test_climb_or_descend_action():
    av = ApAvoidance(AvoidanceParams(fail_action=ACTION_ASCEND_OR_DESCEND))
    below = [(1, np.array([1000.0, 100.0, -100.0]), np.array([-25.0, 0.0, 0.0]))]  # 20 m lower
    cmd = av.update(0.0, OWN, OWN_V, below)
    assert cmd.action == ACTION_ASCEND_OR_DESCEND and cmd.guided_alt_m == pytest.approx(130.0)
    assert cmd.guided_ne_m == pytest.approx((0.0, 0.0))  # the guided point stays here
    av = ApAvoidance(AvoidanceParams(fail_action=ACTION_ASCEND_OR_DESCEND))
    above = [(1, np.array([1000.0, 100.0, -140.0]), np.array([-25.0, 0.0, 0.0]))]
    cmd = av.update(0.0, OWN, OWN_V, above)  # 120 m > RTL altitude 100 m: descend
    assert cmd.guided_alt_m == pytest.approx(110.0)
    low = np.array([0.0, 0.0, -50.0])  # 50 m above home: below the RTL altitude ...
    lower = [(1, np.array([1000.0, 100.0, -60.0]), np.array([-25.0, 0.0, 0.0]))]
    av = ApAvoidance(AvoidanceParams(fail_action=ACTION_ASCEND_OR_DESCEND))
    assert av.update(0.0, low, OWN_V, lower).action == 0  # no action at a sea-level home
    # ... but the source compares the AMSL altitude with it: home at 850 m AMSL descends
    av = ApAvoidance(AvoidanceParams(fail_action=ACTION_ASCEND_OR_DESCEND, home_amsl_m=850.0))
    assert av.update(0.0, low, OWN_V, lower).guided_alt_m == pytest.approx(40.0)


def test_unmodelled_settings_are_refused():
    with pytest.raises(ValueError, match="AVD_F_ACTION 5"):
        ApAvoidance(AvoidanceParams(fail_action=5))
    with pytest.raises(ValueError, match="AVD_F_RCVRY 2"):
        ApAvoidance(AvoidanceParams(fail_recovery=2))
