"""Campaign metrics (companion.campaign.metrics): intervals, the paired risk ratio, and every
per-arm figure on hand-made rows."""

from __future__ import annotations

import pytest

from companion.campaign.metrics import (
    MetricsConfig,
    bootstrap_risk_ratio,
    summarise,
    wilson_interval,
)


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(5, 10)
    assert (lo, hi) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.7225, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_bootstrap_risk_ratio_is_paired_seeded_and_brackets_the_estimate():
    base = [True] * 40 + [False] * 60
    arm = [True] * 4 + [False] * 96
    a = bootstrap_risk_ratio(arm, base, 2000, seed=1)
    assert a == bootstrap_risk_ratio(arm, base, 2000, seed=1)
    assert a["ratio"] == pytest.approx(0.1)
    assert a["lo"] < 0.1 < a["hi"] < 0.3
    assert bootstrap_risk_ratio(arm, [False] * 100, 100, 0)["ratio"] is None


def test_bootstrap_upper_bound_is_inf_not_nan_when_resamples_lose_every_baseline_loss():
    # one baseline loss in 5: over a quarter of the resamples have none, so the upper
    # percentile falls between two infinite ratios
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's inf - inf warning is an error here
        out = bootstrap_risk_ratio([True] * 5, [True] + [False] * 4, 2000, seed=0)
    assert out["ratio"] == 5.0 and out["hi"] == float("inf")


def _row(enc, arm, *, los=0, sep=100.0, nfz=0, done=True, length=1000.0, dev=0.0, cls="standard"):
    return {"encounter": enc, "arm": arm, "class": cls, "losses_of_separation": los,
            "min_separation_m": sep, "nfz_incursions": nfz, "mission_complete": done,
            "flown_length_m": length, "max_deviation_m": dev, "replan_ms_p50": 1.0,
            "replan_ms_p99": 5.0, "error": None}  # fmt: skip


def test_per_arm_figures_on_hand_made_rows():
    rows = [
        _row("e1", "unmitigated", los=1, sep=10.0),
        _row("e2", "unmitigated", los=1, sep=30.0),
        _row("e3", "unmitigated", sep=400.0, cls="clear"),
        _row("e4", "unmitigated", los=2, sep=5.0, cls="dense"),
        _row("e1", "swerve", sep=60.0, length=1100.0, dev=80.0),
        _row("e2", "swerve", los=1, sep=12.0, length=1020.0, dev=40.0),
        _row("e3", "swerve", sep=400.0, dev=70.0, cls="clear", nfz=1),
        _row("e4", "swerve", sep=55.0, done=False, length=3000.0, cls="dense"),
        {"encounter": "e5", "arm": "swerve", "class": "standard", "error": "boom"},
    ]
    cfg = MetricsConfig(n_boot=500)
    out = {(s["class"], s["arm"]): s for s in summarise(rows, ["swerve", "unmitigated"], cfg)}
    sw = out[("all", "swerve")]
    assert sw["encounters"] == 4 and sw["errors"] == 1
    assert (sw["los"]["k"], sw["nmac"]["k"], sw["nfz"]["k"], sw["complete"]["k"]) == (1, 1, 1, 3)
    assert sw["risk_ratio"]["ratio"] == pytest.approx(1 / 3)
    # extra length over the 3 encounters both completed: +10 %, +2 %, 0 %
    assert sw["extra_length_pct"]["n"] == 3
    assert sw["extra_length_pct"]["median"] == pytest.approx(2.0)
    # nuisance: only e3 was cleared by > 100 m unmitigated, and swerve deviated 70 m there,
    # 70 > 50 m more than the unmitigated flight (0 m)
    assert (sw["nuisance"]["k"], sw["nuisance"]["n"]) == (1, 1)
    assert sw["replan_ms"] == {"p50": 1.0, "p99": 5.0}
    un = out[("all", "unmitigated")]
    assert un["los"]["k"] == 3 and un["risk_ratio"]["ratio"] == 1.0
    assert out[("dense", "swerve")]["los"]["k"] == 0
    assert out[("dense", "unmitigated")]["nmac"]["k"] == 1
    assert [c for c, a in out if a == "swerve"] == ["all", "standard", "dense", "clear"]


def test_wilson_interval_holds_the_estimate_at_the_extremes():
    from companion.campaign.metrics import wilson_interval

    for n in (1, 7, 50, 10_000):
        lo, hi = wilson_interval(n, n)
        assert 0.0 < lo < 1.0 and hi == pytest.approx(1.0, abs=1e-12)
        lo, hi = wilson_interval(0, n)
        assert lo == pytest.approx(0.0, abs=1e-12) and 0.0 < hi < 1.0


def test_a_nuisance_is_a_deviation_beyond_the_baselines_own():
    # both cleared by > 100 m unmitigated; the unmitigated flight itself 60 m off the fly-by
    # nominal in e1 (a waypoint flown through on its yaw) and 0 m in e2
    rows = [
        _row("e1", "unmitigated", sep=300.0, dev=60.0, cls="clear"),
        _row("e2", "unmitigated", sep=300.0, cls="clear"),
        _row("e1", "swerve", sep=300.0, dev=80.0, cls="clear"),  # 20 m beyond: no nuisance
        _row("e2", "swerve", sep=300.0, dev=80.0, cls="clear"),  # 80 m beyond: a nuisance
    ]
    out = {(s["class"], s["arm"]): s for s in summarise(rows, ["swerve", "unmitigated"])}
    nuisance = out[("all", "swerve")]["nuisance"]
    assert (nuisance["k"], nuisance["n"]) == (1, 2)
    assert out[("all", "unmitigated")]["nuisance"]["k"] == 0
