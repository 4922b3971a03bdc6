"""Scenario schema (field-path errors) and the built-in library (the encounters really happen)."""

import json

import numpy as np
import pytest
import yaml

import mission.nominal
from mission.scenario import (
    Scenario,
    ScenarioError,
    TrackPoint,
    TrafficSpec,
    builtin_names,
    load_builtin,
    load_scenario,
)
from mission.zones import CircleZone, PolygonZone

BASE = {
    "version": 1,
    "name": "t",
    "origin": {"lat_deg": -19.87, "lon_deg": -43.96, "alt_amsl_m": 850},
    "aircraft": {
        "model": "J3Cub",
        "airspeed_m_s": 23,
        "min_turn_radius_m": 100,
        "safe_radius_m": 50,
    },
    "altitude_m": 120,
    "mission": [{"north_m": 0, "east_m": 0, "yaw_deg": 0}, {"north_m": 2500, "east_m": 0}],
    "no_fly_zones": [{"circle": {"north_m": 900, "east_m": 40, "radius_m": 150}}],
    "traffic": [
        {
            "icao": 0xA00001,
            "callsign": "TRF1",
            "start": {"north_m": 3000, "east_m": 0, "alt_m": 120},
            "velocity": {"north_m_s": -30, "east_m_s": 0, "up_m_s": 0},
            "appear_s": 0,
        }
    ],
    "sensing": {"range_m": 1500, "adsb_rate_hz": 2},
    "wind": {"north_m_s": 0, "east_m_s": 0},
    "duration_s": 400,
}


def write(tmp_path, data, name="head-on.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return p


def mutate(path, value):
    """A deep copy of BASE with the dotted/indexed ``path`` set to ``value`` (DELETE removes)."""
    data = json.loads(json.dumps(BASE))
    keys = path.replace("[", ".").replace("]", "").split(".")
    node = data
    for k in keys[:-1]:
        node = node[int(k)] if k.isdigit() else node[k]
    last = int(keys[-1]) if keys[-1].isdigit() else keys[-1]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return data


DELETE = object()


def test_base_loads(tmp_path):
    sc = load_scenario(write(tmp_path, BASE))
    assert isinstance(sc, Scenario)
    assert sc.mission[1].north_m == 2500 and sc.mission[1].yaw_deg is None
    assert sc.mission[0].acceptance_radius_m == 50
    assert sc.traffic[0].start_ned_m == (3000, 0, -120)
    assert sc.traffic[0].velocity_ned_m_s == (-30, 0, 0)
    assert sc.separation_band_m == 30
    assert sc.sensing.dropout_prob == 0 and sc.sensing.seed == 0
    assert isinstance(sc.no_fly_zones[0], CircleZone)
    assert sc.path == str((tmp_path / "head-on.yaml").resolve())


def test_json_is_valid_yaml(tmp_path):
    sc = load_scenario(write(tmp_path, json.dumps(BASE), "s.json"))
    assert sc.traffic[0].icao == 0xA00001


def test_exact_message_for_nan(tmp_path):
    p = write(tmp_path, mutate("traffic[0].velocity.north_m_s", float("nan")))
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert str(err.value) == (
        f"{p}: traffic[0].velocity.north_m_s: must be a finite number, got nan"
    )
    assert err.value.field == "traffic[0].velocity.north_m_s"
    assert err.value.path == str(p)


@pytest.mark.parametrize(
    ("path", "value", "field", "reason"),
    [
        ("colour", "red", "colour", "unknown key"),
        ("aircraft.wingspan_m", 10, "aircraft.wingspan_m", "unknown key"),
        ("traffic[0].velocity.speed", 3, "traffic[0].velocity.speed", "unknown key"),
        ("no_fly_zones[0].circle.r", 3, "no_fly_zones[0].circle.r", "unknown key"),
        ("name", DELETE, "name", "required"),
        ("duration_s", DELETE, "duration_s", "required"),
        ("aircraft.safe_radius_m", DELETE, "aircraft.safe_radius_m", "required"),
        ("mission[1].east_m", DELETE, "mission[1].east_m", "required"),
        ("traffic[0].icao", DELETE, "traffic[0].icao", "required"),
        ("altitude_m", float("inf"), "altitude_m", "finite"),
        ("origin.lat_deg", float("nan"), "origin.lat_deg", "finite"),
        ("origin.lat_deg", 95.0, "origin.lat_deg", "<= 90"),
        ("mission[0].north_m", "12", "mission[0].north_m", "finite number"),
        ("aircraft.airspeed_m_s", True, "aircraft.airspeed_m_s", "finite number"),
        ("no_fly_zones[0].circle.radius_m", -5, "no_fly_zones[0].circle.radius_m", "> 0"),
        ("no_fly_zones[0].circle.radius_m", 0, "no_fly_zones[0].circle.radius_m", "> 0"),
        ("aircraft.safe_radius_m", -1, "aircraft.safe_radius_m", "> 0"),
        ("aircraft.min_turn_radius_m", -100, "aircraft.min_turn_radius_m", "> 0"),
        ("aircraft.airspeed_m_s", -23, "aircraft.airspeed_m_s", "> 0"),
        ("sensing.range_m", -1, "sensing.range_m", "> 0"),
        ("sensing.adsb_rate_hz", 0, "sensing.adsb_rate_hz", "> 0"),
        ("sensing.position_noise_m", -1, "sensing.position_noise_m", ">= 0"),
        ("sensing.dropout_prob", 1.0, "sensing.dropout_prob", "< 1"),
        ("sensing.seed", 1.5, "sensing.seed", "integer"),
        ("traffic[0].appear_s", -1, "traffic[0].appear_s", ">= 0"),
        ("traffic[0].disappear_s", 0, "traffic[0].disappear_s", "> 0"),
        ("traffic[0].callsign", "TOOLONGNAME", "traffic[0].callsign", "at most 8"),
        ("traffic[0].callsign", "TR\u00c91", "traffic[0].callsign", "printable ASCII"),
        ("traffic[0].icao", 0x1000000, "traffic[0].icao", "[1, 16777215]"),
        ("traffic[0].velocity", DELETE, "traffic[0].velocity", "required"),
        ("traffic[0].velocity.north_m_s", 1000, "traffic[0].velocity", "exceeds"),
        ("version", 2, "version", "unsupported version 2"),
        ("version", "1", "version", "unsupported version"),
        ("mission", [{"north_m": 0, "east_m": 0}], "mission", "at least 2 waypoints"),
        ("mission", [{"north_m": 0, "east_m": 0}] * 2, "mission[1]", "coincides"),
        ("mission", "north", "mission", "must be a list"),
        ("mission[1].acceptance_radius_m", 0, "mission[1].acceptance_radius_m", "> 0"),
        ("no_fly_zones[0]", {"polygon": [[0, 0], [1, 1]]}, "no_fly_zones[0].polygon", "3 points"),
        ("no_fly_zones[0]", {"polygon": [[0, 0], [1, 1], [2, 2]]}, "no_fly_zones[0].polygon",
         "degenerate"),
        ("no_fly_zones[0]", {"polygon": [[0, 0], [200, 100], [200, 0], [0, 150]]},
         "no_fly_zones[0].polygon", "simple"),
        ("no_fly_zones[0]", {"polygon": [[0, 100], [1, 200, 3], [0, 200]]},
         "no_fly_zones[0].polygon[1]", "pair"),
        ("no_fly_zones[0]", {"circle": {"north_m": 2500, "east_m": 0, "radius_m": 10}},
         "no_fly_zones[0]", "contains mission waypoint 1"),
        ("no_fly_zones[0]", {}, "no_fly_zones[0]", "exactly one"),
        ("wind.north_m_s", float("-inf"), "wind.north_m_s", "finite"),
        ("mission_file", "x.plan", "mission", "exactly one"),
        ("mission", DELETE, "mission", "exactly one"),
    ],
)  # fmt: skip
def test_rejections_name_the_field(tmp_path, path, value, field, reason):
    p = write(tmp_path, mutate(path, value))
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert err.value.field == field, str(err.value)
    assert reason in str(err.value)
    assert str(err.value).startswith(f"{p}: {field}: ")


DESIGN_SKETCH = """\
version: 1
name: head-on
origin: {lat_deg: -19.87, lon_deg: -43.96, alt_amsl_m: 850}
aircraft: {model: J3Cub, airspeed_m_s: 23, min_turn_radius_m: 100, safe_radius_m: 50}
altitude_m: 120                      # flight altitude above origin
mission:                             # ordered waypoints; yaw_deg optional (null = free)
  - {north_m: 0, east_m: 0, yaw_deg: 0}
  - {north_m: 2500, east_m: 0, yaw_deg: 0}
mission_file: null                   # or a .plan / .waypoints file instead of `mission`
no_fly_zones:
  - {circle: {north_m: 900, east_m: 40, radius_m: 150}}
  - {polygon: [[1500, -200], [1700, -200], [1700, 100], [1500, 100]]}
traffic:
  - {icao: 0xA00001, callsign: TRF1, start: {north_m: 3000, east_m: 0, alt_m: 120},
     velocity: {north_m_s: -30, east_m_s: 0, up_m_s: 0}, appear_s: 0}
sensing: {range_m: 1500, adsb_rate_hz: 2}
wind: {north_m_s: 0, east_m_s: 0}
duration_s: 400
"""


def test_design_sketch_loads(tmp_path):
    sc = load_scenario(write(tmp_path, DESIGN_SKETCH))
    assert sc.name == "head-on" and sc.mission[1].yaw_deg == 0
    assert isinstance(sc.no_fly_zones[1], PolygonZone) and sc.traffic[0].icao == 0xA00001
    pos, vel = sc.traffic[0].state_at(10.0)
    np.testing.assert_allclose(pos, [2700, 0, -120])


def test_traffic_with_no_motion(tmp_path):
    data = mutate("traffic[0].start", DELETE)
    del data["traffic"][0]["velocity"]
    with pytest.raises(ScenarioError, match=r"traffic\[0\]: no motion given"):
        load_scenario(write(tmp_path, data))


def test_traffic_with_both_motions(tmp_path):
    data = mutate("traffic[0].track", [{"t_s": 0, "north_m": 0, "east_m": 0}] * 2)
    with pytest.raises(ScenarioError, match=r"traffic\[0\]: give either"):
        load_scenario(write(tmp_path, data))


def test_track_times_must_increase(tmp_path):
    data = mutate("traffic[0].start", DELETE)
    del data["traffic"][0]["velocity"]
    data["traffic"][0]["track"] = [
        {"t_s": 0, "north_m": 0, "east_m": 0},
        {"t_s": 0, "north_m": 10, "east_m": 0},
    ]
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, data))
    assert err.value.field == "traffic[0].track[1].t_s"


def test_duplicate_icao_and_duplicate_key(tmp_path):
    data = mutate("traffic", BASE["traffic"] * 2)
    with pytest.raises(ScenarioError, match=r"traffic\[1\].icao: duplicate"):
        load_scenario(write(tmp_path, data))
    text = "version: 1\nname: a\nname: b\n"
    with pytest.raises(ScenarioError, match="duplicate key 'name'"):
        load_scenario(write(tmp_path, text))


def test_invalid_yaml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"invalid YAML: line \d+, column"):
        load_scenario(write(tmp_path, "version: 1\nname: [unclosed\n"))
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match=r"\(top level\): must be a mapping"):
        load_scenario(write(tmp_path, "- 1\n- 2\n"))


def test_constant_velocity_state_at():
    tr = TrafficSpec(1, "A", appear_s=10.0, disappear_s=20.0, start_ned_m=(100.0, 0.0, -120.0),
                     velocity_ned_m_s=(-10.0, 5.0, -1.0))  # fmt: skip
    assert tr.state_at(9.99) is None and tr.state_at(20.0) is None
    pos, vel = tr.state_at(10.0)
    np.testing.assert_allclose(pos, [100, 0, -120])
    pos, vel = tr.state_at(15.0)
    np.testing.assert_allclose(pos, [50, 25, -125])
    np.testing.assert_allclose(vel, [-10, 5, -1])


def test_track_state_at():
    tr = TrafficSpec(2, "B", appear_s=0.0, track=(
        TrackPoint(5.0, 0.0, 0.0, 100.0), TrackPoint(15.0, 100.0, 0.0, 100.0),
        TrackPoint(25.0, 100.0, 200.0, 120.0)))  # fmt: skip
    assert tr.state_at(4.9) is None and tr.state_at(25.1) is None
    pos, vel = tr.state_at(10.0)
    np.testing.assert_allclose(pos, [50, 0, -100])
    np.testing.assert_allclose(vel, [10, 0, 0])
    pos, vel = tr.state_at(20.0)
    np.testing.assert_allclose(pos, [100, 100, -110])
    np.testing.assert_allclose(vel, [0, 20, -2])
    pos, _ = tr.state_at(25.0)
    np.testing.assert_allclose(pos, [100, 200, -120])
    with pytest.raises(ValueError):
        TrafficSpec(3, "C")


# ----------------------------------------------------------------------------- built-ins

REQUIRED = {"empty-leg", "static-zones", "head-on", "crossing-90", "overtaking", "crowded", "demo"}


def nominal_track(sc: Scenario, dt_s=0.5):
    """The mission flown at airspeed with fillets of min_turn_radius_m: (t (T,), ne (T, 2))."""
    return mission.nominal.nominal_track(
        sc.waypoints_ne(), sc.aircraft.min_turn_radius_m, sc.aircraft.airspeed_m_s, dt_s
    )


def test_builtin_library():
    names = builtin_names()
    assert REQUIRED <= set(names)
    for name in names:
        sc = load_builtin(name)
        assert sc.name == name
        assert sc.duration_s <= 300
        assert sc.aircraft.airspeed_m_s == 23 and sc.aircraft.safe_radius_m == 50
        t, _ = nominal_track(sc)
        assert t[-1] < sc.duration_s - 30, name  # room for detours
    crowded = load_builtin("crowded")
    assert len(crowded.traffic) >= 10 and len(crowded.no_fly_zones) >= 2
    assert any(tr.kind == "track" for tr in crowded.traffic)
    demo = load_builtin("demo")
    assert demo.traffic and demo.no_fly_zones and len(demo.mission) == 4
    t, _ = nominal_track(demo)
    assert 150 <= t[-1] <= 250


def test_unknown_builtin():
    with pytest.raises(ScenarioError, match="no built-in scenario 'nope'"):
        load_builtin("nope")


@pytest.mark.parametrize("name", sorted(REQUIRED - {"empty-leg", "static-zones"}))
def test_encounters_really_happen(name):
    """Flying the nominal path, some intruder in the separation band comes within R_safe, and
    every such conflict is sensed at least 25 s before it (a fair warning)."""
    sc = load_builtin(name)
    t, own = nominal_track(sc)
    conflicts = 0
    for tr in sc.traffic:
        states = [tr.state_at(x) for x in t]
        present = np.array([s is not None for s in states])
        if not present.any():
            continue
        pos = np.array([s[0] if s is not None else [np.nan] * 3 for s in states])
        horiz = np.hypot(pos[:, 0] - own[:, 0], pos[:, 1] - own[:, 1])
        in_band = np.abs(-pos[:, 2] - sc.altitude_m) < sc.separation_band_m
        sep = np.where(present & in_band, horiz, np.inf)
        if sep.min() < sc.aircraft.safe_radius_m:
            conflicts += 1
            k = int(np.argmin(sep))
            sensed = np.flatnonzero(present & (horiz < sc.sensing.range_m))
            assert t[k] - t[sensed[0]] >= 25.0, (name, tr.callsign)
    assert conflicts >= 1
    if name == "crowded":
        assert conflicts >= 6


@pytest.mark.parametrize("name", ["static-zones", "demo", "crowded"])
def test_zones_block_the_nominal_path(name):
    sc = load_builtin(name)
    _, own = nominal_track(sc)
    hit = [z for z in sc.no_fly_zones if z.contains(own).any()]
    assert hit
    assert any(isinstance(z, PolygonZone) for z in sc.no_fly_zones)
    # no narrow channels: zones are at least a turn diameter apart
    r = sc.aircraft.min_turn_radius_m
    rings = [boundary(z) for z in sc.no_fly_zones]
    for i in range(len(rings)):
        for j in range(i + 1, len(rings)):
            d = np.linalg.norm(rings[i][:, None, :] - rings[j][None, :, :], axis=2).min()
            assert d > 2 * r, (name, i, j, d)


def boundary(z, n=360):
    """(n, 2) points on a zone's boundary."""
    if isinstance(z, CircleZone):
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return np.column_stack(
            [z.north_m + z.radius_m * np.cos(a), z.east_m + z.radius_m * np.sin(a)]
        )
    v = z.vertices
    w = np.roll(v, -1, axis=0)
    f = np.linspace(0, 1, n // len(v), endpoint=False)[:, None, None]
    return (v + f * (w - v)).reshape(-1, 2)


# --------------------------------------------------------------------------- faults

FAULTS = {
    "seed": 7,
    "link": {
        "loss": 0.2,
        "delay_s": 0.15,
        "jitter_s": 0.05,
        "from_vehicle": {"duplicate": 0.1},
        "to_vehicle": {"reorder": 0.05, "loss": 0.3},
        "blackouts": [{"start_s": 50, "duration_s": 3}],
    },
    "adsb_dropouts": [
        {"icao": 0xA00001, "start_s": 40, "duration_s": 5},
        {"start_s": 60, "duration_s": 1},
    ],
    "gps_glitch": {"start_s": 70, "duration_s": 2, "north_m": 0, "east_m": 200},
    "autopilot_reboot": {"at_s": 80},
    "companion_kill": {"at_s": 90, "restart_after_s": 5},
}


def with_faults(faults):
    data = json.loads(json.dumps(BASE))
    data["faults"] = faults
    return data


def test_faults_section_loads_with_per_direction_overrides(tmp_path):
    sc = load_scenario(write(tmp_path, with_faults(FAULTS)))
    f = sc.faults
    assert f.seed == 7
    up, down = f.link.to_vehicle, f.link.from_vehicle
    assert (up.loss, up.delay_s, up.jitter_s, up.reorder) == (0.3, 0.15, 0.05, 0.05)
    assert up.duplicate == 0
    assert (down.loss, down.delay_s, down.duplicate, down.reorder) == (0.2, 0.15, 0.1, 0.0)
    assert f.link.blackouts[0].contains(52.9) and not f.link.blackouts[0].contains(53.0)
    assert f.adsb_dropouts[0].hides(0xA00001, 41) and not f.adsb_dropouts[0].hides(0xA00002, 41)
    assert f.adsb_dropouts[1].icao is None and f.adsb_dropouts[1].hides(0xA00002, 60.5)
    assert (f.gps_glitch.east_m, f.gps_glitch.window.end_s) == (200, 72)
    assert f.autopilot_reboot.at_s == 80
    assert (f.companion_kill.at_s, f.companion_kill.restart_after_s) == (90, 5)
    assert f.any_vehicle_fault


def test_no_faults_section_means_none_and_seed_defaults_to_the_sensing_seed(tmp_path):
    assert load_scenario(write(tmp_path, BASE)).faults is None
    data = with_faults({"companion_kill": {"at_s": 10}})
    data["sensing"]["seed"] = 42
    f = load_scenario(write(tmp_path, data)).faults
    assert f.seed == 42 and f.companion_kill.restart_after_s is None
    assert not f.any_vehicle_fault  # the kill is the orchestrator's


def test_exact_message_for_a_bad_loss(tmp_path):
    p = write(tmp_path, with_faults({"link": {"loss": 1.5}}))
    with pytest.raises(ScenarioError) as err:
        load_scenario(p, display="head-on.yaml")
    assert str(err.value) == "head-on.yaml: faults.link.loss: must be in [0, 1], got 1.5"


@pytest.mark.parametrize(
    ("faults", "field", "reason"),
    [
        ({"colour": 1}, "faults.colour", "unknown key"),
        ({"seed": -1}, "faults.seed", "[0, "),
        ({"link": {"loss": -0.1}}, "faults.link.loss", "must be in [0, 1]"),
        ({"link": {"loss": float("nan")}}, "faults.link.loss", "finite"),
        ({"link": {"delay_s": -1}}, "faults.link.delay_s", ">= 0"),
        ({"link": {"delay_s": 11}}, "faults.link.delay_s", "<= 10"),
        ({"link": {"jitter_s": "50ms"}}, "faults.link.jitter_s", "finite number"),
        ({"link": {"duplicate": 2}}, "faults.link.duplicate", "must be in [0, 1]"),
        ({"link": {"reorder": True}}, "faults.link.reorder", "finite number"),
        ({"link": {"bandwidth": 9600}}, "faults.link.bandwidth", "unknown key"),
        ({"link": {"to_vehicle": {"loss": 3}}}, "faults.link.to_vehicle.loss", "[0, 1]"),
        ({"link": {"from_vehicle": {"blackouts": []}}}, "faults.link.from_vehicle.blackouts",
         "unknown key"),
        ({"link": {"to_vehicle": 0.2}}, "faults.link.to_vehicle", "must be a mapping"),
        ({"link": {"blackouts": {"start_s": 1}}}, "faults.link.blackouts", "must be a list"),
        ({"link": {"blackouts": [{"start_s": 1}]}}, "faults.link.blackouts[0].duration_s",
         "required"),
        ({"link": {"blackouts": [{"start_s": 1, "duration_s": 0}]}},
         "faults.link.blackouts[0].duration_s", "> 0"),
        ({"link": {"blackouts": [{"start_s": -1, "duration_s": 3}]}},
         "faults.link.blackouts[0].start_s", ">= 0"),
        ({"link": {"blackouts": [{"start_s": 400, "duration_s": 3}]}},
         "faults.link.blackouts[0].start_s", "< 400"),
        ({"adsb_dropouts": [{"icao": 0xB00000, "start_s": 1, "duration_s": 5}]},
         "faults.adsb_dropouts[0].icao", "no intruder has icao 0xb00000"),
        ({"adsb_dropouts": [{"icao": "some", "start_s": 1, "duration_s": 5}]},
         "faults.adsb_dropouts[0].icao", "integer"),
        ({"adsb_dropouts": [{"icao": 0xA00001, "start_s": 1}]},
         "faults.adsb_dropouts[0].duration_s", "required"),
        ({"gps_glitch": {"start_s": 1, "duration_s": 2}}, "faults.gps_glitch",
         "non-zero offset"),
        ({"gps_glitch": {"start_s": 1, "duration_s": 2, "north_m": float("inf")}},
         "faults.gps_glitch.north_m", "finite"),
        ({"gps_glitch": {"start_s": 1, "duration_s": 2, "up_m": 5}}, "faults.gps_glitch.up_m",
         "unknown key"),
        ({"autopilot_reboot": {}}, "faults.autopilot_reboot.at_s", "required"),
        ({"autopilot_reboot": {"at_s": 0}}, "faults.autopilot_reboot.at_s", "> 0"),
        ({"autopilot_reboot": 30}, "faults.autopilot_reboot", "must be a mapping"),
        ({"companion_kill": {"at_s": 500}}, "faults.companion_kill.at_s", "< 400"),
        ({"companion_kill": {"at_s": 10, "restart_after_s": -2}},
         "faults.companion_kill.restart_after_s", "> 0"),
        ([1, 2], "faults", "must be a mapping"),
    ],
)  # fmt: skip
def test_bad_fault_entries_name_the_field(tmp_path, faults, field, reason):
    p = write(tmp_path, with_faults(faults))
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert err.value.field == field, str(err.value)
    assert reason in str(err.value), str(err.value)
    assert str(err.value).startswith(f"{p}: {field}: ")


def test_bad_fault_entry_exits_2_naming_file_and_field(tmp_path):
    import subprocess
    import sys

    p = write(tmp_path, with_faults({"link": {"loss": 1.5}}))
    for command in (["sitl", str(p), "--duration", "1"], ["demo", str(p), "--out", str(tmp_path)]):
        proc = subprocess.run(
            [sys.executable, "-m", "companion", *command], capture_output=True, text=True,
            timeout=60,
        )  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        assert f"{p}: faults.link.loss: must be in [0, 1], got 1.5" in proc.stderr
