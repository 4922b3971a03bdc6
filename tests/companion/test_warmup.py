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
