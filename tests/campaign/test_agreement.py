"""Sim agreement (companion.campaign.agreement) and ``swerve campaign report --against``."""

from __future__ import annotations

import json

import pytest

from companion.campaign.agreement import compare
from companion.campaign.report import write_report
from companion.campaign.rows import RowFile


def _row(enc, arm, sim, *, los=0, sep=100.0, done=True, nfz=0, error=None):
    return {"encounter": enc, "arm": arm, "sim": sim, "class": "standard", "intruders": 2,
            "legs": 1, "losses_of_separation": los, "min_separation_m": sep,
            "nfz_incursions": nfz, "mission_complete": done, "flown_length_m": 1000.0,
            "max_deviation_m": 0.0, "replan_ms_p50": 1.0, "replan_ms_p99": 5.0,
            "safe_radius_m": 50.0, "scenario_file": f"encounters/{enc}.yaml",
            "error": error}  # fmt: skip


SITL = [
    _row("e0", "swerve", "sitl", sep=90.0),
    _row("e1", "swerve", "sitl", los=1, sep=30.0),  # both lost
    _row("e2", "swerve", "sitl", los=1, sep=45.0),  # only the SITL lost
    _row("e3", "swerve", "sitl", sep=70.0, done=False),  # only the SITL did not complete
    _row("e4", "swerve", "sitl", error="boom"),
    _row("e5", "swerve", "sitl", sep=80.0),  # not flown in the other
]
KIN = [
    _row("e0", "swerve", "kinematic", sep=100.0),
    _row("e1", "swerve", "kinematic", los=2, sep=20.0),
    _row("e2", "swerve", "kinematic", sep=55.0),
    _row("e3", "swerve", "kinematic", sep=60.0),
    _row("e4", "swerve", "kinematic"),
    _row("e9", "swerve", "kinematic"),
]


def test_compare_counts_the_two_by_two_tables_and_lists_disagreements_worst_first():
    r = compare(SITL, KIN, ["swerve", "no-vo"])
    assert set(r) == {"swerve"}  # no-vo was flown in neither
    s = r["swerve"]
    assert (s["pairs"], s["errors"]) == (4, 1)
    assert s["los"] == {"both": 1, "only_this": 1, "only_other": 0, "neither": 2,
                        "agreement": 0.75}  # fmt: skip
    assert s["completed"]["only_other"] == 1 and s["completed"]["agreement"] == 0.75
    assert s["incursion"]["agreement"] == 1.0
    # differences here - there: -10, +10, -10, +10
    d = s["min_sep_diff_m"]
    assert (d["n"], d["median"], d["median_abs"]) == (4, 0.0, 10.0)
    assert d["p95_abs"] == pytest.approx(10.0)
    assert [e["encounter"] for e in s["disagreements"]] == ["e2", "e3"]
    assert s["disagreements"][0]["this"]["los"] == 1 and s["disagreements"][0]["other"]["los"] == 0


def test_report_against_another_campaign_writes_the_agreement(tmp_path):
    here, there = tmp_path / "sitl", tmp_path / "kin"
    for d, rows in ((here, SITL), (there, KIN)):
        d.mkdir()
        with RowFile(d / "rows.jsonl").open() as f:
            f.write_all(rows)
    figures = write_report(here, against=there)
    assert figures["agreement"]["arms"]["swerve"]["los"]["only_this"] == 1
    md = (here / "report.md").read_text()
    assert f"## Agreement with `{there}`" in md and "| e2 |" in md
    assert json.loads((here / "metrics.json").read_text())["agreement"]["against"] == str(there)
    with pytest.raises(FileNotFoundError, match="no rows to compare with"):
        write_report(here, against=tmp_path / "nowhere")
