"""``swerve campaign run --sim sitl``: one drawn encounter flown by real ``swerve sitl`` +
``swerve fly`` processes (through ``swerve demo``), its row scored from the SITL's truth log."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from companion.cli import main
from mission.scoring import score
from mission.truth import read_truth_log

pytestmark = pytest.mark.flight

TINY = Path(__file__).parents[1] / "campaign" / "tiny_model.yaml"


def test_sitl_campaign_row_is_the_truth_logs_score(tmp_path):
    out = tmp_path / "camp"
    code = main(["campaign", "run", "--model", str(TINY), "--count", "1", "--seed", "3",
                 "--arms", "swerve", "--sim", "sitl", "--workers", "1", "--out", str(out),
                 "--quiet"])  # fmt: skip
    assert code == 0
    (row,) = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert row["error"] is None and row["sim"] == "sitl" and row["arm"] == "swerve"
    truth = read_truth_log(out / row["sitl_dir"] / "truth.jsonl")
    again = score(truth)
    for k in ("losses_of_separation", "min_separation_m", "nfz_incursions", "mission_complete"):
        assert row[k] == again[k], k
    assert row["mission_complete"]
    assert row["max_deviation_m"] >= 0.0
    assert main(["campaign", "run", "--model", str(TINY), "--count", "1", "--seed", "3",
                 "--arms", "ap-avoidance", "--sim", "sitl", "--out", str(tmp_path / "x"),
                 "--quiet"]) == 2  # fmt: skip
