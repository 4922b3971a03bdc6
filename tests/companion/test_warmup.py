"""The kernel warm-up that ``swerve fly`` runs before it connects: it reaches the kernels."""

from __future__ import annotations

from companion.warmup import warm_kernels


def test_warm_up_runs_the_planner_guidance_and_band_kernels():
    from companion.guidance import kernels as guidance
    from companion.planning import bands, kernels, lshade, zone_kernel

    assert warm_kernels() > 0.0
    for dispatcher in (
        kernels.evaluate_population,
        lshade._trials,
        zone_kernel.zone_violation,
        guidance.closest,
        guidance.field,
        guidance.command,
        guidance.dubins,
        guidance.fly,
        guidance.table_arrays,
        bands._track_margins,
        bands._band_points_kernel,
    ):
        assert dispatcher.signatures, dispatcher.__name__


def _signatures() -> dict[str, int]:
    """Signatures compiled so far of every numba kernel in the planner and guidance."""
    import importlib
    import pkgutil

    import companion.guidance
    import companion.planning

    counts = {}
    for pkg in (companion.planning, companion.guidance):
        for info in pkgutil.iter_modules(pkg.__path__, pkg.__name__ + "."):
            module = importlib.import_module(info.name)
            for name, obj in vars(module).items():
                if hasattr(obj, "signatures") and hasattr(obj, "py_func"):
                    counts[f"{info.name}.{name}"] = len(obj.signatures)
    return counts


def test_after_the_warm_up_a_rejoin_and_a_campaign_encounter_compile_nothing():
    """A restarted companion's first steps (an aircraft off the planned path, a fresh curve
    refined and searched with traffic in view and no zone near) once compiled two kernels
    the warm-up had not reached: 6.8 s of one core inside a SITL flight, 54 s of vehicle
    time at speed-up 8 with no replan."""
    import numpy as np

    from companion.planning.initial_path import Waypoint
    from companion.sim.kinematic import run_closed_loop
    from companion.sim.scenarios import collision_intruder

    warm_kernels()
    before = _signatures()
    wps = [Waypoint(0, 0, 0.0), Waypoint(1000, 0, None), Waypoint(1000, 1000, None)]
    intr = (collision_intruder(0xA1, (1000.0, 500.0), 20.0, -np.pi / 2, 25.0),)
    trace = []
    run_closed_loop(
        wps, intr, (), duration_s=40.0, start_pose=(1000.0, 300.0, np.pi / 2), trace=trace
    )
    assert "rejoined" in trace[0].flags and any(r.optimised for r in trace)
    # and an encounter of the campaign model (a search with one free variable once needed
    # the trials' kernel compiled again: its bounds' columns are contiguous then)
    from companion.sim.kinematic import run_scenario
    from mission.encounter_model import default_model_path, load_model
    from mission.encounters import draw_encounter
    from mission.scenario import parse_scenario_text

    enc = draw_encounter(load_model(default_model_path()), 9, 0)
    run_scenario(parse_scenario_text(enc.yaml(), "0.yaml", None), arm="swerve", seed=0)
    after = _signatures()
    assert {k: (before.get(k), n) for k, n in after.items() if n != before.get(k)} == {}
