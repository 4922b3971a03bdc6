"""rows.jsonl (companion.campaign.rows.RowFile) and campaign planning: whole lines only, torn
last lines dropped, last row per pair wins, resume skips finished pairs, bad input exits 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from companion.campaign.rows import RowFile
from companion.campaign.runner import CampaignError, CampaignSpec, plan_campaign, plan_jobs
from companion.cli import main

TINY = Path(__file__).with_name("tiny_model.yaml")


def test_rows_are_whole_lines_and_a_torn_last_line_is_dropped(tmp_path):
    rf = RowFile(tmp_path / "rows.jsonl")
    with rf.open() as sink:
        sink.write({"encounter": "a", "arm": "swerve", "x": 1, "y": float("inf")})
        sink.write({"encounter": "a", "arm": "swerve", "x": 2})
        sink.write({"encounter": "b", "arm": "swerve", "x": 3})
    with open(rf.path, "ab") as f:
        f.write(b'{"encounter": "c", "arm": "swe')
    rows = rf.read()
    assert [(r["encounter"], r["x"]) for r in rows] == [("a", 2), ("b", 3)]
    rf.repair()
    assert rf.path.read_bytes().endswith(b"\n")
    assert all(json.loads(line) for line in rf.path.read_text().splitlines())
    first = json.loads(rf.path.read_text().splitlines()[0])
    assert first["y"] is None  # inf is not JSON


def test_plan_writes_encounters_and_resume_skips_finished_pairs(tmp_path):
    spec = CampaignSpec(tmp_path, ("swerve", "no-vo"), model_path=TINY, count=3, seed=4)
    jobs, done = plan_jobs(spec)
    assert done == 0 and len(jobs) == 6
    assert sorted((tmp_path / "encounters").iterdir())[0].name == "tiny-s4-000000.yaml"
    assert len({j.run_seed for j in jobs}) == 3  # one planner seed per encounter
    with RowFile(tmp_path / "rows.jsonl").open() as sink:
        sink.write({"encounter": jobs[0].encounter, "arm": jobs[0].arm, "error": None})
        sink.write({"encounter": jobs[1].encounter, "arm": jobs[1].arm, "error": "boom"})
        sink.write(
            {
                "encounter": jobs[2].encounter,
                "arm": jobs[2].arm,
                "error": None,
                "losses_of_separation": 1,
            }
        )
    with pytest.raises(CampaignError, match="--resume"):
        plan_jobs(spec)
    again, done = plan_jobs(spec, resume=True)
    assert done == 2 and [j.key for j in again] == [j.key for j in jobs[1:2] + jobs[3:]]
    # a resume's progress tally starts from the losses already on file, not from zero
    assert plan_campaign(spec, resume=True).losses == {jobs[2].arm: 1, jobs[3].arm: 0}
    other = CampaignSpec(tmp_path, ("swerve",), model_path=TINY, count=3, seed=5)
    with pytest.raises(CampaignError, match="different seed"):
        plan_jobs(other, resume=True)


def test_a_campaign_resumes_with_the_same_model_text_at_another_path_and_not_another_model(
    tmp_path,
):
    out = tmp_path / "camp"
    plan_jobs(CampaignSpec(out, ("swerve",), model_path=TINY, count=2, seed=5))
    meta = json.loads((out / "campaign.json").read_text())
    assert len(meta["model_sha256"]) == 64
    moved = tmp_path / "elsewhere" / "tiny_model.yaml"  # another checkout, another machine
    moved.parent.mkdir()
    moved.write_bytes(TINY.read_bytes())
    jobs, done = plan_jobs(
        CampaignSpec(out, ("swerve",), model_path=moved, count=2, seed=5), resume=True
    )
    assert done == 0 and len(jobs) == 2
    assert json.loads((out / "campaign.json").read_text())["model"] == str(moved)
    moved.write_text(TINY.read_text() + "\n# edited\n")  # the same path, another text
    with pytest.raises(CampaignError, match="different model"):
        plan_jobs(CampaignSpec(out, ("swerve",), model_path=moved, count=2, seed=5), resume=True)


def test_a_models_encounters_are_drawn_as_their_jobs_are_taken_and_resume_skips_done_ones(
    tmp_path, monkeypatch
):
    import mission.encounters

    drawn = []
    real = mission.encounters.draw_encounter

    def counting(model, seed, index):
        drawn.append(index)
        return real(model, seed, index)

    monkeypatch.setattr(mission.encounters, "draw_encounter", counting)
    spec = CampaignSpec(tmp_path, ("swerve", "no-vo"), model_path=TINY, count=4, seed=4)
    plan = plan_campaign(spec)
    assert (plan.done, plan.total) == (0, 8) and drawn == []
    assert not list((tmp_path / "encounters").iterdir())  # nothing written before it is due
    first = [next(plan.jobs), next(plan.jobs)]
    assert drawn == [0] and [j.arm for j in first] == ["swerve", "no-vo"]
    assert [f.name for f in (tmp_path / "encounters").iterdir()] == ["tiny-s4-000000.yaml"]
    rest = list(plan.jobs)
    assert drawn == [0, 1, 2, 3] and len(rest) == 6
    eager, _ = plan_jobs(CampaignSpec(tmp_path / "b", spec.arms, model_path=TINY, count=4, seed=4))
    assert [(j.key, j.scenario_text, j.run_seed) for j in first + rest] == [
        (j.key, j.scenario_text, j.run_seed) for j in eager
    ]
    with RowFile(tmp_path / "rows.jsonl").open() as sink:  # encounters 0 and 2 done, 1 half
        for j in first + rest:
            if j.index in (0, 2) or (j.index == 1 and j.arm == "swerve"):
                sink.write({"encounter": j.encounter, "arm": j.arm, "error": None})
    drawn.clear()
    again = plan_campaign(spec, resume=True)
    assert (again.done, again.total) == (5, 8)
    assert [(j.index, j.arm) for j in again.jobs] == [(1, "no-vo"), (3, "swerve"), (3, "no-vo")]
    assert drawn == [1, 3]  # the finished ones are not drawn again


def test_scenarios_option_takes_files_and_directories(tmp_path):
    from mission.scenario import builtin_names

    src = Path(__file__).parents[2] / "mission" / "scenarios"
    spec = CampaignSpec(tmp_path, ("swerve",), scenarios=(src,))
    jobs, _ = plan_jobs(spec)
    assert [j.encounter for j in jobs] == builtin_names()
    crowded = next(j for j in jobs if j.encounter == "crowded")
    assert crowded.descriptors["class"] == "dense" and crowded.seed is None
    assert (tmp_path / "encounters" / "crowded.yaml").read_text() == (
        src / "crowded.yaml"
    ).read_text()


def test_class_option_flies_only_that_class_with_the_full_draws_ids_and_seeds(tmp_path):
    from mission.encounter_model import load_model
    from mission.encounters import draw_encounter, encounter_class

    model = load_model(TINY)
    drawn = [draw_encounter(model, 4, i).descriptors["class"] for i in range(60)]
    assert [encounter_class(model, 4, i) for i in range(60)] == drawn
    assert {"dense", "clear", "standard"} <= set(drawn)  # the test has each class to pick
    full, _ = plan_jobs(CampaignSpec(tmp_path / "all", ("swerve",), model_path=TINY, count=60,
                                     seed=4))  # fmt: skip
    spec = CampaignSpec(tmp_path / "d", ("swerve",), model_path=TINY, count=60, seed=4,
                        classes=("dense", "clear"))  # fmt: skip
    jobs, _ = plan_jobs(spec)
    assert jobs == [j for j in full if j.descriptors["class"] in ("dense", "clear")]
    meta = json.loads((tmp_path / "d" / "campaign.json").read_text())
    assert meta["classes"] == ["clear", "dense"] and meta["encounters"] == len(jobs)
    # a resume with other classes (or none) is refused; one with the same classes is not
    with pytest.raises(CampaignError, match="different classes"):
        plan_jobs(CampaignSpec(tmp_path / "d", ("swerve",), model_path=TINY, count=60, seed=4),
                  resume=True)  # fmt: skip
    assert plan_jobs(spec, resume=True)[0] == jobs


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--count", "2", "--arms", "swerve,bogus"], "'bogus' is not available"),
        (["--count", "0"], "--count N"),
        (["--model", "MISSING.yaml", "--count", "1"], "MISSING.yaml: cannot read"),
        (["--scenarios", "nowhere", "--arms", "swerve"], "nowhere: no such file"),
        (["--count", "1", "--sim", "sitl", "--arms", "unmitigated"], "not available"),
        (["--count", "1", "--class", "dense,heavy"], "--class: heavy; classes: standard"),
        (["--scenarios", "x.yaml", "--class", "dense"], "takes no --scenarios"),
    ],
)
def test_bad_input_exits_2_naming_the_problem(tmp_path, capsys, argv, message):
    argv = [a if a != "MISSING.yaml" else str(tmp_path / a) for a in argv]
    code = main(["campaign", "run", "--out", str(tmp_path / "out"), "--quiet", *argv])
    assert code == 2
    assert message in capsys.readouterr().err


def test_bad_model_field_exits_2_naming_file_and_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.read_text().replace("speed_m_s: {min: 15", "speed_m_s: {min: 95"))
    code = main(["campaign", "run", "--model", str(bad), "--count", "1", "--out",
                 str(tmp_path / "o"), "--quiet"])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "bad.yaml: traffic.speed_m_s: min 95 > max 45" in err


def test_an_error_row_says_where_in_swerve_it_was_raised():
    from companion.campaign.rows import describe_error
    from companion.planning.basis import check_degree

    try:
        check_degree(0)
    except ValueError as exc:
        text = describe_error(exc)
    assert text.startswith("ValueError: degree must be >= 1, got 0 (at ")
    assert "companion/planning/basis.py:" in text and text.endswith(" in check_degree)")
