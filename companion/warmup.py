"""Compile the numba kernels (or load them from numba's on-disk cache) before a flight needs them.

Input: none. Output: the seconds it took. State: numba's cache beside the sources (or in a
per-user directory where that is not writable).

Why: a kernel compiles on its first call, and the first call of all of them together costs
about half a minute of one core on a fresh checkout -- holding the interpreter lock, so that a
first replan inside a flight would stall the setpoint stream. ``swerve fly`` calls
:func:`warm_kernels` before it connects and the set-up (``make``) once after installing; with
the cache in place it takes a fraction of a second. It flies a short kinematic encounter that
exercises the planner's paths (offline legs with a zone to go round, traffic in view, a
conflict to solve, guidance), a second one without zones from off the planned path (the
rejoin, a short curve refined) and asks the direction bands for a way out directly, with the
argument types the flight code uses, so that no kernel is compiled later for another
signature. ``python -m companion.warmup`` runs it and says how long it took.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["warm_kernels"]


def warm_kernels() -> float:
    """Run every compiled kernel once (module docstring); the elapsed seconds."""
    t0 = time.perf_counter()
    from companion.guidance.vector_field import (
        GuidanceParams,
        PathTable,
        guidance_command,
        vector_field,
    )
    from companion.planning.bands import band_curve, resolution
    from companion.planning.initial_path import Waypoint
    from companion.planning.nurbs import NurbsCurve
    from companion.planning.planner import PlannerConfig
    from companion.planning.problem import Intruders, PlanningLimits
    from companion.sim.dubins import DubinsParams, DubinsState, dubins_step
    from companion.sim.kinematic import run_closed_loop
    from companion.sim.scenarios import collision_intruder

    wps = (
        Waypoint(0.0, 0.0, 0.0),
        Waypoint(1500.0, 0.0, None),
        Waypoint(1500.0, 900.0, np.pi / 2),
    )
    zones = (
        ("circle", 700.0, 120.0, 120.0),
        ("polygon", [(1000.0, -250.0), (1150.0, -250.0), (1150.0, -90.0), (1000.0, -90.0)]),
    )
    intruders = (
        collision_intruder(0xA1, (450.0, 0.0), 450.0 / 23.0, np.pi, 20.0),
        collision_intruder(0xA2, (600.0, 0.0), 600.0 / 23.0, -np.pi / 2, 25.0),
    )
    lim = PlanningLimits()
    run_closed_loop(wps, intruders, zones, PlannerConfig(lim, offline_evals=400), duration_s=12.0)
    # no zones (the zone terms are then a shared read-only array), traffic in view, and an
    # aircraft off its planner's path: the rejoin's fresh curve, refined before its search
    run_closed_loop(
        wps[:2],
        intruders[:1],
        (),
        PlannerConfig(lim, offline_evals=400),
        duration_s=6.0,
        start_pose=(700.0, 300.0, np.pi / 2),
    )
    intr = Intruders(
        np.array([[300.0, 0.0], [250.0, 120.0]]),
        np.array([[-20.0, 0.0], [0.0, -20.0]]),
        np.full(2, lim.safe_radius_m + lim.vo_margin_m),
    )
    track, hold, _ = resolution(np.zeros(2), 0.0, intr, lim, 30.0)
    tail = NurbsCurve(np.column_stack([np.linspace(0.0, 1500.0, 10), np.zeros(10)]), None, 3)
    band_curve(tail, track, hold, np.array([1500.0, 0.0]), 0.0, lim, intr)
    # guidance as the flight's setpoint loop calls it (the loop above flies compiled stretches)
    table = PathTable.from_curves([tail])
    gp = GuidanceParams()
    for hint in (None, 3):
        vector_field(table, np.array([10.0, 5.0]), gp, hint)
        table.closest(np.array([10.0, 5.0]), hint)
        guidance_command(table, np.array([10.0, 5.0]), 0.1, gp, hint)
    dubins_step(DubinsState(0.0, 0.0, 0.0), 0.1, 0.02, DubinsParams())
    return time.perf_counter() - t0


def main() -> int:
    print(f"swerve: compiled kernels ready in {warm_kernels():.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
