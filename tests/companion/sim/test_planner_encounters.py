"""Two encounters of the default campaign model that showed a planner failure, flown in the
kinematic closed loop with and without the fix (each fails without it).

Both are the campaign's own files (``swerve campaign run --seed 0``, encounters 15 and 125),
flown with the campaign's planner seed for their (seed, index), with the one fix alone, with
neither and as shipped:

- ``default-s0-000015``: two intruders, two legs, the second crossing leg 2 soon after
  waypoint 1. Each leg planned on its own, every replan near the waypoint saw a clear curve
  up to it and the conflict only once the cut was on leg 2, with too little of it left to turn
  (32 m at the closest, R_safe 50 m). ``PlannerConfig.span`` plans through the waypoint.
- ``default-s0-000125``: one intruder crossing leg 2 at 38 m/s, seen 46 s ahead. The search
  stayed infeasible for 26 s and the curves it ranked best by summed VO violation kept
  flying a 42-45 m pass. ``PlannerConfig.separation_first`` flies the candidate that keeps
  the most separation instead.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from companion.campaign.runner import run_seed
from companion.planning.planner import PlannerConfig
from companion.sim.kinematic import run_scenario, scenario_limits
from mission.scenario import load_scenario

HERE = Path(__file__).with_name("encounters")


def _fly(index: int, **changes):
    sc = load_scenario(HERE / f"default-s0-{index:06d}.yaml")
    config = replace(PlannerConfig(limits=scenario_limits(sc)), **changes)
    return run_scenario(sc, arm="swerve", seed=run_seed(0, index), config=config)


FIXES = ("span", "separation_first")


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
