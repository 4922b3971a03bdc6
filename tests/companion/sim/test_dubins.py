"""Dubins aircraft: exact arcs, saturation."""

from __future__ import annotations

import numpy as np
import pytest

from companion.sim.dubins import DubinsParams, DubinsState, dubins_step


def test_full_turn_at_max_rate_is_a_circle_of_min_radius():
    p = DubinsParams(23.0, 1 / 100)
    s = DubinsState(0.0, 0.0, 0.0)
    period = 2 * np.pi / p.max_turn_rate_rad_s
    n = 1000
    pts = []
    for _ in range(n):
        s = dubins_step(s, 10.0, period / n, p)  # saturates
        pts.append(s.position_m)
    pts = np.array(pts)
    assert np.allclose(np.hypot(pts[:, 0], pts[:, 1] - 100.0), 100.0, atol=1e-6)
    assert np.allclose(s.position_m, [0.0, 0.0], atol=1e-6)
    assert np.isclose(s.t_s, period)


def test_zero_turn_rate_flies_straight_on_its_course():
    p = DubinsParams()
    s = dubins_step(DubinsState(0.0, 0.0, np.pi / 2), 0.0, 1.0, p)
    assert np.allclose(s.position_m, [0.0, 23.0]) and s.course_rad == np.pi / 2


@pytest.mark.parametrize("command", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_command_flies_straight(command):
    p = DubinsParams()
    start = DubinsState(10.0, -5.0, 0.3, 2.0)
    assert dubins_step(start, command, 0.5, p) == dubins_step(start, 0.0, 0.5, p)


def test_left_turn_saturates_at_the_same_rate():
    p = DubinsParams(23.0, 1 / 100)
    s = dubins_step(DubinsState(0.0, 0.0, 0.0), -10.0, 1.0, p)
    assert np.isclose(s.course_rad, -p.max_turn_rate_rad_s)
    assert s.east_m < 0  # counter-clockwise: towards the west of a northbound start
    assert np.isclose(np.hypot(s.north_m, s.east_m + 100.0), 100.0)
