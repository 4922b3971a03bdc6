"""The campaign arms and how the kinematic closed loop flies them.

Input: a parsed scenario, an arm name from :data:`ARMS` and the planner seed. Output:
:class:`ArmOutcome` — the ``mission.scoring.score`` summary of the flight's truth, the wall
replan latencies (ms) and the largest distance of the flown track from the nominal path.

The arms (issue #12): ``swerve`` (the planner as shipped, VO on), ``no-vo`` (the plain
replanner), ``unmitigated`` (the mission flown with no avoidance), ``ap-avoidance`` (a model of
ArduPlane's AP_Avoidance). The closed loop that flies them is ``companion.sim.kinematic``'s
``run_scenario(scenario, *, arm=..., seed=...)``; a build whose ``run_scenario`` has no ``arm``
parameter flies ``swerve`` and ``no-vo`` only (``use_vo``), with the optimiser bounded by its
evaluation budget alone (no deadline) and latency read from ``time.perf_counter``, so runs
repeat exactly while the latency is still measured. :func:`supported_arms` says which arms
this build flies; the SITL flies ``swerve`` and ``no-vo`` only (``swerve fly [--no-vo]``).
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["ARMS", "SITL_ARMS", "ArmOutcome", "supported_arms", "fly_kinematic"]

ARMS = ("swerve", "no-vo", "unmitigated", "ap-avoidance")
SITL_ARMS = ("swerve", "no-vo")


@dataclass(frozen=True)
class ArmOutcome:
    summary: dict
    replan_ms: np.ndarray
    max_deviation_m: float


def _has_arm_parameter() -> bool:
    from companion.sim.kinematic import run_scenario

    return "arm" in inspect.signature(run_scenario).parameters


def supported_arms(sim: str = "kinematic") -> tuple[str, ...]:
    """The arms ``sim`` ("kinematic" or "sitl") can fly in this build."""
    if sim == "sitl":
        return SITL_ARMS
    return ARMS if _has_arm_parameter() else SITL_ARMS


def fly_kinematic(scenario, arm: str, seed: int) -> ArmOutcome:
    """Fly ``scenario`` with ``arm`` in the kinematic closed loop (ValueError: unknown or
    unsupported arm)."""
    from companion.sim.kinematic import run_scenario

    if arm not in ARMS:
        raise ValueError(f"unknown arm {arm!r} (arms: {', '.join(ARMS)})")
    if _has_arm_parameter():
        res = run_scenario(scenario, arm=arm, seed=seed)
        return ArmOutcome(res.summary, np.asarray(res.replan_ms, float), float(res.max_deviation_m))
    if arm not in SITL_ARMS:
        raise ValueError(f"arm {arm!r} is not available in this build of the kinematic loop")
    from companion.planning.planner import PlannerConfig
    from companion.planning.problem import PlanningLimits
    from mission.encounters import max_deviation_m

    ac = scenario.aircraft
    limits = PlanningLimits(
        airspeed_m_s=float(ac.airspeed_m_s),
        min_turn_radius_m=float(ac.min_turn_radius_m),
        safe_radius_m=float(ac.safe_radius_m),
        view_range_m=float(scenario.sensing.range_m),
        use_vo=arm == "swerve",
    )
    config = replace(PlannerConfig(limits=limits), deadline_s=None)
    res = run_scenario(
        scenario, use_vo=arm == "swerve", seed=seed, config=config, clock=time.perf_counter
    )
    reached = res.summary["waypoint_reached_s"]
    until = reached[-1] if res.summary["mission_complete"] and reached else None
    dev = max_deviation_m(res.own_m, scenario, until, res.t_s)
    return ArmOutcome(res.summary, np.asarray(res.replan_ms, float), dev)
