"""PlannerAdapter over the real replanner: built on the first replan from the aircraft's
position and course, tracks converted, outcome fields mapped, completion reported."""

from __future__ import annotations

import numpy as np

from companion.fly.flight_plan import FlightPlan
from companion.fly.replanner import AircraftSettings, PlannerOptions, build_plan_source
from companion.state import Track, VehicleState, Waypoint
from mission.frames import GeoOrigin

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
SETTINGS = AircraftSettings(23.0, 100.0, 50.0, 1500.0, 30.0)


def state(n, e=0.0, t=0.0):
    """Flying north at 23 m/s; the adapter needs only position, velocity and yaw."""
    return VehicleState(t, n, e, -120.0, 23.0, 0.0, yaw_rad=0.0, origin=ORIGIN)


def test_adapter_plans_from_the_aircraft_and_reports_traffic_and_completion():
    plan = FlightPlan((Waypoint(2000.0, 0.0, None, 50.0, 120.0),), (), ORIGIN, "test")
    source = build_plan_source(plan, SETTINGS, PlannerOptions(offline_evals=2000, deadline_s=None))
    first = source.replan(state(100.0), (), 0.0)
    assert first.table is not None and first.feasible and not first.complete
    assert first.leg == 0 and first.legs == 1
    start = first.table.points_m[0]
    np.testing.assert_allclose(start, [100.0, 0.0], atol=1.0)  # starts at the aircraft
    gap = np.hypot(*(first.table.points_m - [2000.0, 0.0]).T).min()
    assert gap < 5.0  # through the waypoint (the planner adds a run-out past it)
    intruder = Track(
        0xA00001, "HEAD1", 1.0, np.array([900.0, 0.0, -120.0]), np.array([-25.0, 0.0, 0.0])
    )
    out = source.replan(state(123.0, t=1.0), (intruder,), 1.0)
    assert out.intruders == 1
    assert set(out.info) >= {"accepted", "optimised", "flags", "planner_ms", "nfev"}
    done = None
    for k, n in enumerate(np.arange(200.0, 2100.0, 23.0)):
        done = source.replan(state(float(n), t=2.0 + k), (), 2.0 + k)
        if done.complete:
            break
    assert done.complete


def test_reset_rebuilds_the_planner_from_the_new_position():
    plan = FlightPlan((Waypoint(2000.0, 0.0, None, 50.0, 120.0),), (), ORIGIN, "test")
    source = build_plan_source(plan, SETTINGS, PlannerOptions(offline_evals=2000, deadline_s=None))
    source.replan(state(100.0), (), 0.0)
    source.reset()
    out = source.replan(state(-300.0, 200.0, t=0.0), (), 0.0)
    np.testing.assert_allclose(out.table.points_m[0], [-300.0, 200.0], atol=1.0)


def test_reset_resumes_at_the_leg_it_was_on():
    plan = FlightPlan(
        (Waypoint(1000.0, 0.0, None, 50.0, 120.0), Waypoint(1000.0, 1500.0, None, 50.0, 120.0)),
        (),
        ORIGIN,
        "test",
    )
    source = build_plan_source(plan, SETTINGS, PlannerOptions(offline_evals=2000, deadline_s=None))
    out = None
    for k, n in enumerate(np.arange(100.0, 1100.0, 23.0)):  # fly through waypoint 1 (north)
        out = source.replan(state(float(n), t=float(k)), (), float(k))
    assert out.leg == 1 and out.legs == 2
    source.reset()  # a reboot: the new planner goes to waypoint 2 only, not back to 1
    after = source.replan(state(1100.0, 100.0, t=0.0), (), 0.0)
    assert after.leg == 1 and after.legs == 2
    pts = after.table.points_m
    assert np.hypot(*(pts - [1000.0, 1500.0]).T).min() < 5.0
    assert np.hypot(*(pts - [1000.0, 0.0]).T).min() > 100.0  # not back through waypoint 1
