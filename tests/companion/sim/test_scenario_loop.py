"""Scenario-driven closed loop: mission.scenario built-ins drive the kinematic loop."""

from __future__ import annotations

import numpy as np
import pytest

from companion.sim.kinematic import run_scenario
from mission.scenario import load_builtin
from mission.truth import header_from_scenario


def test_builtin_scenario_is_flown_at_its_altitude_and_scored_under_the_sitl_header():
    sc = load_builtin("head-on")
    r = run_scenario(sc, use_vo=True, duration_s=2.0)
    assert r.truth.header == header_from_scenario(sc, 50.0)  # dt_s 0.02
    assert np.all(r.truth.own_ned[:, 2] == -sc.altitude_m)
    head = sc.traffic[0]
    assert head.icao in r.intruders_m and head.icao in r.truth.intruders  # same altitude
    np.testing.assert_allclose(r.truth.intruders[head.icao].ned_m[0], head.state_at(0.0)[0])
    assert r.replans == 21 and r.summary["scenario"] == "head-on"


@pytest.mark.slow
def test_builtin_scenario_runs_and_ignores_traffic_outside_the_vertical_band():
    # crowded's HIGH1 crosses leg 1 80 m above the mission as planned around t = 30 s
    sc = load_builtin("crowded")
    high = [t.icao for t in sc.traffic if t.callsign == "HIGH1"]
    assert high
    r = run_scenario(sc, use_vo=True, duration_s=35.0)
    assert high[0] not in r.intruders_m  # outside the 30 m band: never sensed
    assert high[0] in r.truth.intruders  # but in the truth log
    assert r.replans == 351 and r.losses_of_separation == 0
    assert r.min_separation_m is None or r.min_separation_m > sc.aircraft.safe_radius_m
    assert np.allclose(r.own_m[0], [sc.mission[0].north_m, sc.mission[0].east_m])
    # the mission as planned (the avoiding flight may pass elsewhere) is overflown by it, and
    # scoring agrees that is no loss of separation
    plain = run_scenario(sc, arm="unmitigated", duration_s=35.0)
    truth = plain.truth.intruders[high[0]]  # at its own altitude
    own = plain.truth.own_ned[truth.sample_index]
    assert np.allclose(own[:, 2], -sc.altitude_m)
    assert np.all(np.abs(truth.ned_m[:, 2] - own[:, 2]) > sc.separation_band_m)
    horizontal = np.hypot(*(truth.ned_m[:, :2] - own[:, :2]).T)
    assert horizontal.min() < sc.aircraft.safe_radius_m
    assert plain.losses_of_separation == 0  # (nobody else comes near in these 35 s)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_crowded_builtin_completes_safely_and_without_wandering(seed):
    # seeds 1 and 2 once flew off: best-effort steps in conflicts grew the current curve to
    # 20 km loops and the mission never finished (seed 2 also lost separation at 46 m)
    sc = load_builtin("crowded")
    r = run_scenario(sc, use_vo=True, seed=seed)
    assert r.mission_complete and all(r.waypoint_reached)
    assert r.losses_of_separation == 0 and r.min_separation_m >= sc.aircraft.safe_radius_m
    assert r.nfz_incursions == 0
    nominal_m = 4514.0  # the scenario's fly-by path
    assert r.flown_length_m < 1.3 * nominal_m
