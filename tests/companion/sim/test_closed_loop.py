"""Kinematic closed loop (Dubins aircraft + vector field + online planner), VO on.

Acceptance per encounter: no loss of separation (R_safe), no no-fly-zone incursion, every
waypoint reached in order with the requested yaw within 10 degrees, flown curvature <= kappa_max
(+5%), all as ``mission.scoring`` scores the run's truth log. The VO-off runs are reported by
``swerve bench planner``, not asserted here.
"""

from __future__ import annotations

import numpy as np
import pytest

from companion.planning.problem import PlanningLimits
from companion.sim.kinematic import run_closed_loop
from companion.sim.outcome import IntruderTruth, Trajectory, truth_header, truth_log
from companion.sim.scenarios import NAMES, encounter
from companion.sim.traffic import Intruder, TrafficModel
from mission.scenario import builtin_names
from mission.scoring import score

LIM = PlanningLimits()


def _check(r, e):
    assert r.mission_complete
    assert r.losses_of_separation == 0, r.min_separation_m
    if r.min_separation_m is not None:
        assert r.min_separation_m >= LIM.safe_radius_m
    if e.zones:
        assert r.nfz_incursions == 0 and r.min_nfz_clearance_m >= 0.0
    assert all(r.waypoint_reached), r.waypoint_miss_m
    assert max(r.waypoint_yaw_error_deg) <= 10.0
    assert r.max_flown_curvature_per_m <= 1.05 * LIM.kappa_max_per_m
    # flown until the last waypoint was reached: longer than the straight line to its circle
    start, goal = e.waypoints[0], e.waypoints[-1]
    straight = np.hypot(*(goal.position_m - start.position_m)) - goal.acceptance_radius_m
    assert r.flown_length_m > straight


def _straight_flight_losses(e) -> int:
    """Losses of separation if the aircraft flew its north leg straight at 23 m/s."""
    t = np.arange(0.0, e.duration_s, 0.1)
    own = np.column_stack([LIM.airspeed_m_s * t, np.zeros((len(t), 2))])
    vel = np.tile([LIM.airspeed_m_s, 0.0, 0.0], (len(t), 1))
    traffic = TrafficModel.of(e.intruders)
    intr = {
        i.icao: [np.full((len(t), 3), np.nan), np.full((len(t), 3), np.nan)] for i in e.intruders
    }
    for k, tk in enumerate(t):
        for icao, _, pos, v in traffic.truth_at(tk):
            intr[icao][0][k], intr[icao][1][k] = pos, v
    traj = Trajectory(
        t, own, vel, np.zeros(len(t)), np.full(len(t), LIM.airspeed_m_s),
        {i: IntruderTruth("", p, v) for i, (p, v) in intr.items()},
    )  # fmt: skip
    header = truth_header(e.waypoints, e.zones, safe_radius_m=LIM.safe_radius_m,
                          min_turn_radius_m=LIM.min_turn_radius_m, rate_hz=10.0)  # fmt: skip
    return score(truth_log(header, traj))["losses_of_separation"]


@pytest.mark.parametrize(
    "name", ["synthetic-head-on", "synthetic-crossing", "synthetic-overtaking"]
)
def test_single_intruder_encounter_is_avoided_where_flying_straight_would_lose_separation(name):
    e = encounter(name)
    assert _straight_flight_losses(e) == 1  # the designed conflict
    r = run_closed_loop(e.waypoints, e.intruders, e.zones, duration_s=e.duration_s)
    _check(r, e)
    assert r.optimised > 0


@pytest.mark.slow
def test_crowded_encounter_12_intruders_2_zones_is_flown_safely():
    e = encounter("synthetic-crowded-12")
    assert len(e.intruders) >= 10 and len(e.zones) >= 2
    r = run_closed_loop(e.waypoints, e.intruders, e.zones, duration_s=e.duration_s)
    _check(r, e)
    assert r.optimised > 0


def test_encounter_names_differ_from_the_builtin_scenarios():
    assert not set(NAMES) & set(builtin_names())
    for name in NAMES:
        assert encounter(name).name == name
    with pytest.raises(ValueError, match="unknown name 'head-on'"):
        encounter("head-on")


def test_closed_loop_is_deterministic_and_accepts_plain_intruder_lists():
    e = encounter("synthetic-crossing")
    intr = [Intruder(1, 1000.0, 1200.0, 0.0, -25.0)]
    a = run_closed_loop(e.waypoints, intr, (), duration_s=30.0, seed=3)
    b = run_closed_loop(e.waypoints, intr, (), duration_s=30.0, seed=3)
    assert np.array_equal(a.own_m, b.own_m)
    assert a.replans == 301 and set(a.intruders_m) == {1}


@pytest.mark.parametrize(
    "start",
    [(1000.0, 300.0, np.pi / 2), (700.0, 250.0, np.pi / 2), (400.0, -250.0, -np.pi / 2)],
    ids=["on-leg-1-past-wp1", "beside-leg-1", "beside-leg-0-heading-away"],
)
def test_an_aircraft_elsewhere_than_its_planner_thinks_rejoins_and_reaches_every_waypoint(start):
    """The planner was built from waypoint 0 but the aircraft is somewhere else when its
    path takes effect (a restarted companion whose start pose was stale by then). Before the
    rejoin, guidance took the first two of these along leg 1 past waypoint 1 -- never within
    its acceptance radius -- while the planner's cut held on leg 0: the mission never
    completed. Now the planner flies it from where it is to waypoint 1, then on."""
    from companion.planning.initial_path import Waypoint

    wps = [Waypoint(0, 0, 0.0), Waypoint(1000, 0, None), Waypoint(1000, 1000, None)]
    trace = []
    r = run_closed_loop(wps, (), (), duration_s=400.0, start_pose=start, trace=trace)
    assert r.mission_complete and all(r.waypoint_reached), r.waypoint_miss_m
    assert "rejoined" in trace[0].flags
    assert sum("rejoined" in x.flags for x in trace) <= 3  # no thrashing
    assert r.max_flown_curvature_per_m <= 1.05 * LIM.kappa_max_per_m
