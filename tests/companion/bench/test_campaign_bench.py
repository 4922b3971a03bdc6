"""swerve bench campaign: the plumbing (quick), the model sample and the fixed random sample."""

from __future__ import annotations

import json

import numpy as np

from companion.bench import campaign
from companion.bench.cli import BENCHES
from mission.nominal import fillet_path


def test_random_encounters_are_collision_courses_and_repeat():
    a = campaign.random_encounter(np.random.default_rng(5), "r")
    b = campaign.random_encounter(np.random.default_rng(5), "r")
    assert a == b
    for i in range(10):
        sc = campaign.random_encounter(np.random.default_rng(i), f"r{i}")
        assert 1 <= len(sc.traffic) <= 4 and 2 <= len(sc.mission) <= 3
        nominal = fillet_path(sc.waypoints_ne(), sc.aircraft.min_turn_radius_m)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(nominal, axis=0).T))])
        for tr in sc.traffic:
            # flying the nominal path unmitigated, the aircraft passes within R_safe of it
            t = arc[::5] / sc.aircraft.airspeed_m_s
            nominal_t = nominal[::5]
            pos = np.array([tr.state_at(float(tt))[0][:2] for tt in t])
            assert np.min(np.hypot(*(pos - nominal_t).T)) < sc.aircraft.safe_radius_m


def test_quick_bench_reports_every_arm_with_outcomes(capsys):
    assert BENCHES["campaign"] == "companion.bench.campaign"
    res = campaign.run(quick=True)
    json.dumps(res)  # JSON-able
    arms = {"swerve", "no-vo", "unmitigated", "ap-avoidance"}
    assert set(res["arms"]) == arms and set(res["fixed_sample"]["arms"]) == arms
    assert res["model"]["name"] == "default" and res["model"]["seed"] == campaign.MODEL_SEED
    assert res["sample"] == [f"default-s{campaign.MODEL_SEED}-{i:06d}" for i in range(2)]
    assert res["target"]["judged_on"] == "model sample"
    for a in res["arms"].values():
        assert a["encounters"] == 2 and len(a["rows"]) == 2
        assert a["encounters_per_min_per_core"] > 0 and a["cpu_s_max"] >= a["cpu_s_median"]
        assert all(r["sim_s"] <= campaign.QUICK_DURATION_S + 1e-9 for r in a["rows"])
    for a in res["fixed_sample"]["arms"].values():
        assert a["encounters"] == 1 and a["rows"][0]["scenario"] == res["fixed_sample"]["sample"][0]
    text = campaign.describe(res)
    assert "enc/min/core" in text and "model sample" in text and "fixed sample" in text


def test_model_sample_is_flown_as_the_campaign_flies_it():
    """The bench's model encounter gives the campaign's row for it (same draw, same seed)."""
    from companion.campaign.rows import Job, run_job
    from companion.campaign.runner import _drawn, run_seed
    from mission.encounter_model import default_model_path, load_model

    name, scenarios, seeds = campaign.model_sample(count=1, seed=3)
    assert name == "default" and seeds == [run_seed(3, 0)]
    res = campaign.measure(scenarios, ["swerve"], seeds=seeds, progress=False)
    eid, seed, index, text, desc, file = _drawn(load_model(default_model_path()), 3, 0)
    row = run_job(Job(eid, seed, index, "swerve", "kinematic", run_seed(3, 0), text, file, desc))
    assert row["error"] is None and scenarios[0].name == eid
    assert res["swerve"]["rows"][0]["min_sep_m"] == row["min_separation_m"]
    assert res["swerve"]["rows"][0]["sim_s"] == row["sim_seconds"]


def test_measure_wants_one_seed_per_scenario():
    import pytest

    with pytest.raises(ValueError, match="2 seeds for 1 scenarios"):
        campaign.measure([object()], ["unmitigated"], seeds=[1, 2])


def test_measure_takes_any_scenarios():
    from mission.scenario import load_builtin

    res = campaign.measure([load_builtin("head-on")], ["unmitigated"], duration_s=70.0)
    row = res["unmitigated"]["rows"][0]
    assert row["scenario"] == "head-on" and row["los"] == 1  # it flies through the intruder
