"""The four campaign arms, flown by the kinematic loop on a built-in scenario."""

from __future__ import annotations

import numpy as np
import pytest

from companion.planning.initial_path import Waypoint
from companion.sim.ap_avoidance import ApAvoidance
from companion.sim.kinematic import ARMS, run_scenario
from companion.sim.outcome import max_deviation_m
from mission.scenario import load_builtin


@pytest.fixture(scope="module")
def head_on():
    sc = load_builtin("head-on")
    return sc, {arm: run_scenario(sc, arm=arm) for arm in ARMS}


def test_unmitigated_loses_separation_and_the_avoiding_arms_do_not(head_on):
    sc, runs = head_on
    assert runs["unmitigated"].losses_of_separation == 1
    assert runs["unmitigated"].min_separation_m < 1.0  # it flies through the intruder
    assert runs["unmitigated"].max_deviation_m < 1.0  # on the nominal path throughout
    for arm in ("swerve", "ap-avoidance"):
        r = runs[arm]
        assert r.losses_of_separation == 0 and r.min_separation_m > sc.aircraft.safe_radius_m
        assert r.mission_complete and r.max_deviation_m > sc.aircraft.safe_radius_m
    for r in runs.values():
        assert r.summary["scenario"] == "head-on" and r.mission_complete


def test_unmitigated_hands_the_planner_no_traffic(head_on):
    _, runs = head_on
    assert runs["unmitigated"].optimised == 0 and runs["swerve"].optimised > 0
    assert runs["unmitigated"].flags.get("fast_path", 0) == runs["unmitigated"].replans - 1


def test_ap_avoidance_moves_horizontally_away_and_resumes_the_mission():
    sc = load_builtin("crossing-90")
    av = ApAvoidance()
    r = run_scenario(sc, arm="ap-avoidance", avoidance=av)
    whats = [w for _, w in av.events]
    assert whats[0] == "avoid action 3" and "resume AUTO" in whats
    t_avoid = av.events[0][0]
    # it acts on the 300 m / 30 s test: when the relative motion comes within 300 m inside 30 s
    un = run_scenario(sc, arm="unmitigated")
    own, intr = un.truth.own_ned, next(iter(un.truth.intruders.values()))
    d = np.hypot(*(intr.ned_m[:, :2] - own[intr.sample_index, :2]).T)
    t_ca = un.t_s[intr.sample_index[int(np.argmin(d))]]
    v_rel = np.hypot(*(intr.vel_ned_m_s[0, :2] - un.truth.own_vel[0, :2]))
    assert 5.0 < t_ca - t_avoid <= 30.0 + 300.0 / v_rel + 0.2
    assert r.losses_of_separation == 0 and r.mission_complete
    assert np.all(r.truth.own_ned[:, 2] == -sc.altitude_m)  # the horizontal action stays level


def test_ap_avoidance_climb_action_changes_altitude_only_while_avoiding():
    from companion.sim.ap_avoidance import AvoidanceParams

    sc = load_builtin("head-on")
    av = ApAvoidance(AvoidanceParams(fail_action=2))
    r = run_scenario(sc, arm="ap-avoidance", avoidance=av)
    alt = -r.truth.own_ned[:, 2]
    # co-altitude, so not above it: it descends (at 850 m AMSL, "above the RTL altitude") ...
    assert alt.max() == sc.altitude_m and alt.min() < sc.altitude_m - 10.0
    assert alt[0] == sc.altitude_m and abs(alt[-1] - sc.altitude_m) < 1e-9  # and comes back
    assert "avoid action 2" in [w for _, w in av.events]


def test_same_seed_same_summary_for_every_arm():
    sc = load_builtin("crossing-90")
    for arm in ARMS:
        a = run_scenario(sc, arm=arm, seed=4, duration_s=60.0)
        b = run_scenario(sc, arm=arm, seed=4, duration_s=60.0)
        assert a.summary == b.summary and a.max_deviation_m == b.max_deviation_m


def test_unknown_arm_is_refused_with_its_name():
    with pytest.raises(ValueError, match="'vo-off'.*swerve, no-vo, unmitigated, ap-avoidance"):
        run_scenario(load_builtin("head-on"), arm="vo-off")


def test_max_deviation_is_measured_from_the_fly_by_path():
    wps = [Waypoint(0.0, 0.0, 0.0), Waypoint(1000.0, 0.0), Waypoint(1000.0, 1000.0)]
    # a track along the first leg 40 m east of it, then exactly through the corner's arc
    track = np.column_stack([np.linspace(0, 800, 81), np.full(81, 40.0)])
    assert max_deviation_m(track, wps, 100.0) == pytest.approx(40.0, abs=0.5)
    # the corner waypoint itself is off the fly-by path by r (1/sin(45) - 1)... for a 90 deg
    # corner the arc's midpoint is r (sqrt 2 - 1) from the corner: 41.4 m
    corner = np.array([[1000.0, 0.0]])
    assert max_deviation_m(corner, wps, 100.0) == pytest.approx(100 * (2**0.5 - 1), abs=0.5)


def test_offline_legs_are_remembered_per_mission_and_fly_the_same():
    from companion.planning import initial_path as legs_mod
    from companion.planning.planner import PlannerConfig
    from companion.sim.kinematic import run_closed_loop

    wps = [Waypoint(0.0, 0.0, 0.0), Waypoint(1200.0, 0.0), Waypoint(1500.0, 900.0)]
    cfg = PlannerConfig(offline_evals=600)  # the turn needs the offline search
    legs_mod._LEGS_CACHE.clear()
    a = run_closed_loop(wps, (), (), cfg, duration_s=30.0, seed=2)
    assert len(legs_mod._LEGS_CACHE) == 1
    b = run_closed_loop(wps, (), (), cfg, duration_s=30.0, seed=2)  # remembered
    legs_mod._LEGS_CACHE.clear()
    c = run_closed_loop(wps, (), (), cfg, duration_s=30.0, seed=2, use_vo=False)  # recomputed
    assert np.array_equal(a.own_m, b.own_m) and np.array_equal(a.own_m, c.own_m)
    d = run_closed_loop(wps, (), (), cfg, duration_s=30.0, seed=3)  # another seed: its own
    assert len(legs_mod._LEGS_CACHE) == 2 and d.summary["scenario"] == a.summary["scenario"]


def test_wall_latencies_are_measured_beside_a_deterministic_summary():
    sc = load_builtin("head-on")
    r = run_scenario(sc, arm="swerve", duration_s=10.0)
    assert r.replan_ms.size == r.replans == r.summary["replans"] == 101
    assert np.all(r.replan_ms > 0.0)  # measured on the wall clock
    assert r.summary["replan_ms_p50"] is None and r.summary["replan_ms_p99"] is None
    frozen = run_scenario(sc, arm="swerve", duration_s=10.0, latency_clock=None)
    assert np.all(frozen.replan_ms == 0.0)  # the planner's own (frozen) clock
