"""Initial leg paths: straight when possible, yaws honoured, offline DE-NURBS around zones."""

from __future__ import annotations

import numpy as np
import pytest

from companion.planning.initial_path import Waypoint, plan_leg, plan_legs, resolve_yaws
from companion.planning.problem import PlanningLimits
from mission.zones import ZoneSet

LIM = PlanningLimits()


def _unit(v):
    return v / np.linalg.norm(v)


def test_straight_when_yaws_lie_along_the_chord():
    leg = plan_leg(np.zeros(2), 0.3, 1000 * np.array([np.cos(0.3), np.sin(0.3)]), 0.3, LIM)
    assert leg.feasible and leg.flags == ()
    assert leg.report["max_kappa_per_m"] < 1e-9
    assert leg.report["length_m"] == pytest.approx(1000.0, rel=1e-9)


@pytest.mark.parametrize("yaw_goal", [np.pi / 2, -np.pi / 4])
def test_curved_leg_honours_end_yaws_and_turn_radius(yaw_goal):
    b = np.array([1500.0, 800.0])
    leg = plan_leg(np.zeros(2), 0.0, b, yaw_goal, LIM, max_evals=3000, seed=2)
    c = leg.curve
    assert leg.feasible
    assert np.allclose(c.evaluate(0.0), [0, 0]) and np.allclose(c.evaluate(1.0), b)
    assert np.allclose(_unit(c.derivative(0.0)), [1.0, 0.0], atol=1e-9)
    assert np.allclose(_unit(c.derivative(1.0)), [np.cos(yaw_goal), np.sin(yaw_goal)], atol=1e-9)
    s = np.linspace(0, 1, 20001)
    assert c.curvature(s).max() <= LIM.kappa_max_per_m


def test_offline_run_finds_a_path_around_known_zones():
    zones = ZoneSet.from_specs(
        [
            ("circle", 600.0, 30.0, 150.0),
            ("polygon", [(1100, -200), (1300, -200), (1300, 100), (1100, 100)]),
        ]
    )
    leg = plan_leg(
        np.zeros(2), 0.0, np.array([1800.0, 0.0]), 0.0, LIM, zones, max_evals=8000, seed=4
    )
    assert leg.feasible, leg.report
    pts = leg.curve.evaluate(np.linspace(0, 1, 4001))
    assert zones.signed_distance(pts).min() >= LIM.safe_radius_m
    assert leg.curve.curvature(np.linspace(0, 1, 20001)).max() <= LIM.kappa_max_per_m


def test_waypoints_too_close_for_the_turn_radius_give_a_defined_result():
    # a U-turn in 60 m: only loops can do it; a tiny budget may not find one
    leg = plan_leg(np.zeros(2), 0.0, np.array([0.0, 60.0]), np.pi, LIM, max_evals=300, seed=0)
    assert leg.feasible or leg.flags == ("leg_infeasible",)
    assert np.allclose(leg.curve.evaluate(1.0), [0.0, 60.0])
    assert np.allclose(_unit(leg.curve.derivative(1.0)), [-1.0, 0.0], atol=1e-9)


def test_yaw_resolution_and_bad_waypoints():
    wps = [Waypoint(0, 0), Waypoint(1000, 0), Waypoint(1000, 1000, 0.5), Waypoint(0, 1000)]
    yaws = resolve_yaws(wps)
    assert yaws[0] == pytest.approx(0.0)
    assert yaws[1] == pytest.approx(np.pi / 4)  # bisector of north and east
    assert yaws[2] == 0.5
    assert yaws[3] == pytest.approx(np.pi)
    with pytest.raises(ValueError, match="at least 2"):
        resolve_yaws(wps[:1])
    with pytest.raises(ValueError, match=r"waypoints\[1\]"):
        resolve_yaws([Waypoint(0, 0), Waypoint(float("nan"), 0)])
    with pytest.raises(ValueError, match="coincides"):
        plan_legs([Waypoint(0, 0), Waypoint(0, 0)], LIM)
