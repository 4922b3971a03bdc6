"""The scenario's sensing model in the kinematic loop (companion.sim.sensing)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from companion.sim.kinematic import run_scenario
from companion.sim.sensing import SensedTraffic, imperfect
from mission.scenario import load_builtin


def _noisy(sc, **kw):
    return dataclasses.replace(sc, sensing=dataclasses.replace(sc.sensing, **kw))


def test_tracks_carry_the_model_noise_dropouts_and_report_rate():
    sc = _noisy(load_builtin("head-on"), position_noise_m=10.0, dropout_prob=0.3, adsb_rate_hz=2.0)
    assert imperfect(sc.sensing) and not imperfect(load_builtin("head-on").sensing)
    spec = sc.traffic[0]
    sensed = SensedTraffic(
        sc.traffic, sc.sensing, sc.origin, separation_band_m=30.0, view_range_m=5000.0
    )
    errors = []
    own = np.array([2000.0, 0.0, -sc.altitude_m])  # the intruder passes it at t = 45 s
    for k in range(600):  # 60 s at the replan rate
        t = 0.1 * k
        for tr in sensed.tracks(t, own):
            truth, _ = spec.state_at(t)
            errors.append(float(np.hypot(*(tr.position_ned_m[:2] - truth[:2]))))
    errors = np.array(errors)
    assert errors.size > 400  # tracked most of the time (dropouts coast on the prediction)
    assert 3.0 < np.median(errors) < 30.0  # the 10 m noise is there, in the planner's view
    r = sensed.emitter
    assert r.reports_dropped > 0.15 * (r.reports_sent + r.reports_dropped)


@pytest.mark.slow
def test_auto_applies_the_model_only_when_imperfect_and_runs_repeat():
    sc = load_builtin("head-on")
    truth = run_scenario(sc, arm="swerve")
    assert run_scenario(sc, arm="swerve", sensing="auto").summary == truth.summary
    noisy = _noisy(sc, position_noise_m=8.0, velocity_noise_m_s=0.5, latency_s=0.3)
    a = run_scenario(noisy, arm="swerve")
    b = run_scenario(noisy, arm="swerve")
    assert a.summary == b.summary  # seeded: same sensing draws
    assert a.summary != truth.summary  # the planner saw something else
    assert run_scenario(noisy, arm="swerve", sensing="truth").summary == truth.summary
    with pytest.raises(ValueError, match="sensing"):
        run_scenario(sc, arm="swerve", sensing="perfect")
