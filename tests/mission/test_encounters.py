"""Encounter models and draws (mission.encounter_model, mission.encounters): pure, seeded,
valid scenario files, conflicts by construction, zones off the path, strict model schema."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from mission.encounter_model import (
    EncounterModelError,
    default_model_path,
    load_model,
    parse_model,
)
from mission.encounters import draw_encounter, max_deviation_m, nominal_miss_m
from mission.nominal import fillet_path
from mission.scenario import load_scenario, parse_scenario
from mission.zones import ZoneSet

MODEL = load_model(default_model_path())
N = 120
DRAWS = [draw_encounter(MODEL, 7, i) for i in range(N)]


def _raw() -> dict:
    return yaml.safe_load(default_model_path().read_text())


def test_a_draw_is_a_pure_function_of_model_seed_and_index():
    again = draw_encounter(MODEL, 7, 5)
    assert again.scenario == DRAWS[5].scenario
    assert again.yaml() == DRAWS[5].yaml()
    assert draw_encounter(MODEL, 8, 5).scenario != DRAWS[5].scenario
    assert DRAWS[6].scenario != DRAWS[5].scenario
    # a model differing in one distribution draws a different encounter
    other = replace(MODEL, speed_m_s=replace(MODEL.speed_m_s, hi=30.0))
    assert draw_encounter(other, 7, 5).scenario["traffic"] != DRAWS[5].scenario["traffic"]


def test_every_draw_is_a_scenario_file_that_reloads_exactly(tmp_path):
    for e in DRAWS[:30]:
        f = tmp_path / f"{e.id}.yaml"
        f.write_text(e.yaml())
        loaded = load_scenario(f)
        direct = parse_scenario(e.scenario, f.name)
        assert replace(loaded, path=None) == replace(direct, path=None)
        assert loaded.name == e.id


def test_conflicting_classes_pass_under_r_safe_unmitigated_and_clear_ones_do_not_by_design():
    r_safe = MODEL.aircraft.safe_radius_m
    for e in DRAWS:
        sc = parse_scenario(e.scenario)
        miss = nominal_miss_m(sc)
        assert miss == pytest.approx(e.nominal_miss_m)
        assert len(miss) == len(sc.traffic) >= 1
        if e.cls != "clear":
            assert max(miss) < r_safe, e.id
        for t in sc.traffic:
            speed = math.hypot(*t.velocity_ned_m_s[:2])
            assert 15.0 - 1e-9 <= speed <= 45.0 + 1e-9
            assert abs(-t.start_ned_m[2] - sc.altitude_m) < sc.separation_band_m


def test_missions_legs_turns_and_classes_follow_the_model():
    legs = {len(e.scenario["mission"]) - 1 for e in DRAWS}
    assert legs == {1, 2, 3}
    for e in DRAWS:
        w = np.array([[p["north_m"], p["east_m"]] for p in e.scenario["mission"]])
        d = np.diff(w, axis=0)
        lengths = np.hypot(d[:, 0], d[:, 1])
        assert np.all((lengths >= 900 - 1e-6) & (lengths <= 2000 + 1e-6))
        for a, b in zip(d[:-1], d[1:], strict=True):
            turn = math.degrees(math.acos(np.clip(a @ b / np.hypot(*a) / np.hypot(*b), -1, 1)))
            assert turn <= 100.0 + 1e-6
        n = len(e.scenario["traffic"])
        assert (10 <= n <= 20) if e.cls == "dense" else (1 <= n <= 4)
    classes = [e.cls for e in DRAWS]
    assert classes.count("standard") > 0.7 * N
    assert classes.count("dense") >= 1 and classes.count("clear") >= 1
    assert 0.12 * N < sum(bool(e.scenario["no_fly_zones"]) for e in DRAWS) < 0.4 * N
    imperfect = sum(e.descriptors["imperfect_sensing"] for e in DRAWS)
    assert 0.15 * N < imperfect < 0.45 * N


def test_closest_approaches_spread_along_the_whole_path():
    fractions = []
    for e in DRAWS:
        for t in e.scenario["traffic"]:
            sc = parse_scenario({**e.scenario, "traffic": [t]})
            path = fillet_path(sc.waypoints_ne(), sc.aircraft.min_turn_radius_m)
            t_nom = np.sum(np.hypot(*np.diff(path, axis=0).T)) / sc.aircraft.airspeed_m_s
            times = np.arange(0, t_nom, 0.5)
            own = path[np.minimum((times * 23).astype(int), len(path) - 1)]
            pos = np.array([sc.traffic[0].state_at(x)[0][:2] if sc.traffic[0].present(x)
                            else (np.inf, np.inf) for x in times])  # fmt: skip
            fractions.append(times[np.argmin(np.hypot(*(pos - own).T))] / t_nom)
    hist, _ = np.histogram(fractions, bins=4, range=(0, 1))
    assert np.all(hist > 0.1 * len(fractions)), hist


def test_zones_stay_off_the_nominal_path_and_the_waypoints():
    with_zones = [e for e in DRAWS if e.scenario["no_fly_zones"]]
    assert with_zones
    for e in with_zones:
        sc = parse_scenario(e.scenario)
        zs = ZoneSet(tuple(sc.no_fly_zones))
        path = fillet_path(sc.waypoints_ne(), sc.aircraft.min_turn_radius_m)
        assert float(np.min(zs.signed_distance(path))) >= 0.95 * 20.0 - 0.1, e.id
        assert float(np.min(zs.signed_distance(sc.waypoints_ne()))) >= 200.0, e.id


def test_max_deviation_measures_the_distance_from_the_nominal_path():
    sc = parse_scenario(DRAWS[0].scenario)
    path = fillet_path(sc.waypoints_ne(), sc.aircraft.min_turn_radius_m)
    assert max_deviation_m(path, sc) < 0.05
    start, nxt = path[0], path[40]
    normal = np.array([-(nxt - start)[1], (nxt - start)[0]]) / np.hypot(*(nxt - start))
    bent = path.copy()
    bent[20] = bent[20] + 30.0 * normal
    assert max_deviation_m(bent, sc) == pytest.approx(30.0, abs=0.2)
    t = np.arange(len(bent), dtype=float)
    assert max_deviation_m(bent, sc, until_s=10.0, t_s=t) < 0.05


@pytest.mark.parametrize(
    ("edit", "field", "reason"),
    [
        (lambda d: d.update(extra=1), "extra", "unknown key"),
        (lambda d: d.update(version=2), "version", "unsupported version"),
        (lambda d: d["traffic"]["speed_m_s"].update(min=50), "traffic.speed_m_s", "empty range"),
        (lambda d: d["traffic"]["miss_distance_m"].update(max=50),
         "traffic.miss_distance_m.max", "under aircraft.safe_radius_m"),
        (lambda d: d["traffic"]["vertical_offset_m"].update(max=30),
         "traffic.vertical_offset_m", "separation band"),
        (lambda d: d["traffic"]["dense"]["count"].update(min=3),
         "traffic.dense.count.min", "told apart"),
        (lambda d: d["zones"].update(probability=1.5), "zones.probability", "<= 1"),
        (lambda d: d["mission"]["legs"].update(max=2.5), "mission.legs.max", "integer"),
        (lambda d: d["sensing"].pop("latency_s"), "sensing.latency_s", "required"),
        (lambda d: d["wind"]["speed_m_s"].update(max=float("nan")), "wind.speed_m_s.max",
         "finite"),
        (lambda d: d.update(name="a b"), "name", "names files"),
    ],
)  # fmt: skip
def test_bad_models_are_rejected_naming_file_field_and_reason(edit, field, reason):
    raw = _raw()
    edit(raw)
    with pytest.raises(EncounterModelError) as exc:
        parse_model(raw, "bad.yaml")
    assert exc.value.path == "bad.yaml"
    assert exc.value.field == field
    assert reason in exc.value.reason


def test_load_model_names_the_file_for_yaml_errors(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("version: 1\nversion: 1\n")
    with pytest.raises(EncounterModelError, match="m.yaml: invalid YAML"):
        load_model(f)
    with pytest.raises(EncounterModelError, match="cannot read"):
        load_model(tmp_path / "missing.yaml")
