"""Eleven encounters of the default campaign model that showed a planner or guidance failure,
flown in the kinematic closed loop with and without the fix (each fails without it).

All are the campaign's own files (``swerve campaign run --seed 0``, encounters 15, 125, 829
and 953; ``--seed 3``, encounter 608), flown with the campaign's planner seed for their
(seed, index), with the fix and without it:

- ``default-s0-000015``: two intruders, two legs, the second crossing leg 2 soon after
  waypoint 1. Each leg planned on its own, every replan near the waypoint saw a clear curve
  up to it and the conflict only once the cut was on leg 2, with too little of it left to turn
  (32 m at the closest, R_safe 50 m). ``PlannerConfig.span`` plans through the waypoint.
  (``advance_reached`` alone keeps it too, so "without" turns that off as well.)
- ``default-s0-000125``: one intruder crossing leg 2 at 38 m/s, seen 46 s ahead. The search
  stayed infeasible for 26 s and the curves it ranked best by summed VO violation kept
  flying a 42-45 m pass. ``PlannerConfig.separation_first`` flies the candidate that keeps
  the most separation instead.
- ``default-s0-000829``: three intruders on one leg that passes a zone. With the zone's
  whole 60 m clearance (R_safe + zone margin) a constraint, the searches had no room on the
  zone's side and flew a 42 m pass. With ``PlanningLimits.zone_min_clearance_m`` (25 m) the
  rest is a buffer the planner pays to use, and it uses it for the traffic.
- ``default-s0-000953``: two intruders, two legs. A rescue flew a detour loop whose way back
  passed waypoint 1, where the path goes on along leg 2; on the new path guidance took the
  globally closest point, on leg 2, and cut the loop there; the planner, projecting from its
  cut on the loop, rejoined only once the aircraft was a turn radius off it (17 m at the
  closest). Guidance now follows a new path from its start
  (:data:`companion.guidance.vector_field.NEW_PATH_HINT`). The planner came to fly that loop
  with the VO checked only within its horizon's reach; with the whole path checked
  (``PlanningLimits.vo_whole_path``, the default since) it passes without it, so the test
  flies the horizon-limited VO, where the guidance fault shows.
- ``default-s3-000608``: three intruders, two legs, perfect sensing (so no tracker in the
  loop). With the VO checked only within the horizon's reach (460 m of path) a conflict
  beyond it counts as feasible until the cut brings it inside, and here it came too late:
  a 12 m pass 4.5 s after waypoint 1. ``PlanningLimits.vo_whole_path`` checks the whole
  curve. (Traced: seed 3's 369, in the README.)
- ``default-s4-000655`` and ``default-s4-000894`` (``--seed 4``): one leg between two zones,
  two to four intruders, a conflict from the first seconds. The direction bands ignored the
  zones, and their way out was a turn towards one, which g1 rejects: the rescue and the
  separation-first step had nothing zone-clear to fly (33 m and 36 m passes).
  ``PlannerConfig.band_zones`` keeps the bands' tracks clear of the zones.
- ``default-s4-000440`` and ``default-s4-001184``: an intruder crossing close to a waypoint,
  the closest approach 4-6 s after it (41 m and 13 m). The waypoint counted (within its
  50 m) two seconds before the aircraft got to the point itself, and for those two seconds
  the curve to it was too short to change. ``PlannerConfig.advance_reached`` drops the rest
  of the way to a waypoint reached when the curve through it conflicts.
- ``default-s4-001579`` and ``default-s4-003237``: a conflict just after a waypoint, where
  the curve on to the next goal runs into a zone near its far end (780 m and 1,720 m from
  the aircraft). Every candidate the separation-first step had crossed that zone somewhere
  along it, and a candidate that breaks g1 anywhere is never flown: the planner flew the
  best effort into the conflict (5 m and 16 m passes). ``PlannerConfig.zones_ahead_only``
  (off by default: measured, see the planner's docstring) asks the candidates to keep the
  zones over the look-ahead their separation is judged over only.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

import companion.sim.kinematic as kinematic
from companion.campaign.runner import run_seed
from companion.planning.planner import PlannerConfig
from companion.sim.kinematic import run_scenario, scenario_limits
from mission.scenario import load_scenario

HERE = Path(__file__).with_name("encounters")


def _fly(index: int, limits: dict | None = None, seed: int = 0, **changes):
    sc = load_scenario(HERE / f"default-s{seed}-{index:06d}.yaml")
    lim = replace(scenario_limits(sc), **(limits or {}))
    config = replace(PlannerConfig(limits=lim), **changes)
    return run_scenario(sc, arm="swerve", seed=run_seed(seed, index), config=config)


FIXES = ("span", "separation_first", "advance_reached")  # off in "the planner without them"


@pytest.mark.slow
@pytest.mark.parametrize(("index", "option", "flag"), [(15, "span", "spanned"),
                                                       (125, "separation_first",
                                                        "separation_first")])  # fmt: skip
def test_the_fix_keeps_separation_that_the_planner_without_it_loses(index, option, flag):
    none = dict.fromkeys(FIXES, False)
    alone = _fly(index, **{**none, option: True})  # this fix only
    assert alone.flags.get(flag, 0) >= 1
    assert alone.losses_of_separation == 0, alone.min_separation_m
    assert alone.mission_complete and alone.summary["nfz_incursions"] == 0
    off = _fly(index, **none)  # the same flight without either
    assert flag not in off.flags
    assert off.losses_of_separation >= 1, off.min_separation_m
    shipped = _fly(index)  # both, as shipped
    assert shipped.losses_of_separation == 0 and shipped.mission_complete


@pytest.mark.slow
def test_the_zone_buffer_is_given_up_for_traffic_and_the_zone_itself_is_not():
    strict = _fly(829, limits=dict(zone_min_clearance_m=None))  # all 60 m a constraint
    assert strict.losses_of_separation >= 1, strict.min_separation_m
    assert strict.summary["min_nfz_clearance_m"] > 59.0
    shipped = _fly(829)
    assert shipped.losses_of_separation == 0, shipped.min_separation_m
    assert shipped.mission_complete and shipped.summary["nfz_incursions"] == 0
    clearance = shipped.summary["min_nfz_clearance_m"]
    assert 20.0 < clearance < 59.0  # into the buffer, not to the zone


@pytest.mark.slow
def test_guidance_follows_a_new_path_from_its_start_and_keeps_the_detour(monkeypatch):
    horizon = dict(vo_whole_path=False)  # the planner that flies the detour loop here
    shipped = _fly(953, limits=horizon)
    assert shipped.losses_of_separation == 0, shipped.min_separation_m
    assert shipped.mission_complete and shipped.summary["nfz_incursions"] == 0
    monkeypatch.setattr(kinematic, "NEW_PATH_HINT", None)  # a new path's global closest point
    cut = _fly(953, limits=horizon)
    assert cut.losses_of_separation >= 1, cut.min_separation_m
    assert cut.flags.get("rejoined", 0) > shipped.flags.get("rejoined", 0)


@pytest.mark.slow
def test_the_vo_over_the_whole_path_sees_a_conflict_beyond_the_horizon_in_time():
    edge = _fly(608, limits=dict(vo_whole_path=False), seed=3)  # VO within 460 m of path
    assert edge.losses_of_separation >= 1, edge.min_separation_m
    shipped = _fly(608, seed=3)
    assert shipped.losses_of_separation == 0, shipped.min_separation_m
    assert shipped.mission_complete and shipped.summary["nfz_incursions"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("index", [655, 894])
def test_the_bands_way_out_keeps_clear_of_the_zones(index):
    blind = _fly(index, seed=4, band_zones=False)  # the bands as if there were no zones
    assert blind.losses_of_separation >= 1, blind.min_separation_m
    shipped = _fly(index, seed=4)
    assert shipped.losses_of_separation == 0, shipped.min_separation_m
    assert shipped.mission_complete and shipped.summary["nfz_incursions"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("index", [440, 1184])
def test_a_waypoint_reached_is_not_flown_to_into_a_conflict(index):
    to_the_point = _fly(index, seed=4, advance_reached=False)
    assert to_the_point.losses_of_separation >= 1, to_the_point.min_separation_m
    assert "advanced_reached" not in to_the_point.flags
    shipped = _fly(index, seed=4)
    assert shipped.flags.get("advanced_reached", 0) >= 1
    assert shipped.losses_of_separation == 0, shipped.min_separation_m
    assert shipped.mission_complete and shipped.summary["nfz_incursions"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("index", [1579, 3237])
def test_a_way_out_that_keeps_the_zones_over_its_look_ahead_keeps_separation(index):
    shipped = _fly(index, seed=4)  # zone-clear all along, or not flown
    assert shipped.losses_of_separation >= 1, shipped.min_separation_m
    ahead = _fly(index, seed=4, zones_ahead_only=True)
    assert ahead.flags.get("separation_first", 0) >= 1
    assert ahead.losses_of_separation == 0, ahead.min_separation_m
    assert ahead.mission_complete and ahead.summary["nfz_incursions"] == 0
