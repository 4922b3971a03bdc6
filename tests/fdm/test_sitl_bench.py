"""swerve bench sitl plumbing: the quick run returns every figure, measured in the same run,
and the harness it times does the work it claims (JSBSim frames per sim second, a count)."""

from __future__ import annotations

import json
import math

import pytest

from fdm import bench
from fdm.sim import PHYSICS_RATE_HZ

RATES = (
    "realtime_factor",
    "bare_jsbsim_realtime_factor",
    "aircraft_only_realtime_factor",
    "no_io_realtime_factor",
)


@pytest.mark.slow
def test_quick_bench_reports_harness_and_anchor():
    result = bench.run(quick=True)
    assert json.loads(json.dumps(result)) == result  # what --json prints
    assert result["benchmark"] == "sitl" and result["quick"] is True
    assert result["sim_seconds_per_run"] == 5.0 and result["repeats"] == 1
    for key in RATES:
        assert result[key] > 0
    assert {k: len(v) for k, v in result["all_runs"].items()} == dict.fromkeys(
        ("bare", "aircraft", "no_io", "full"), 1
    )
    assert math.isfinite(result["harness_overhead_us_per_step"])
    # the timed harness integrated JSBSim in lockstep: 120 frames per second of sim time
    assert result["physics_frames_per_sim_second"] == PHYSICS_RATE_HZ
    assert result["meets_target"] == (result["realtime_factor"] >= 100.0)
    text = bench.describe(result)
    assert "bare JSBSim (anchor)" in text and "full harness" in text


def test_harness_run_counts_jsbsim_frames_per_sim_second():
    from mission.scenario import load_builtin

    rate, frames_per_sim_s = bench._harness(load_builtin(bench.SCENARIO), 2.0, with_io=True)
    assert rate > 0
    assert frames_per_sim_s == pytest.approx(PHYSICS_RATE_HZ, rel=1e-9)
