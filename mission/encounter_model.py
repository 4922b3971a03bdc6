"""Encounter model files, format version 1: the distributions campaign encounters are drawn from.

Input: a YAML file (or text, or a parsed mapping). Output: a frozen :class:`EncounterModel`.
Stateless. Validated strictly, like scenario files: unknown keys, missing fields, wrong types,
NaN/inf, empty ranges (``min > max``), probabilities outside [0, 1] and distributions that
cannot give a conflict (a miss distance not under ``safe_radius_m``, a vertical offset outside
the separation band) raise :class:`EncounterModelError` naming the file, the field path and
the reason. :mod:`mission.encounters` draws encounters from a model.

Top-level keys (every range is ``{min, max}``, drawn uniformly; counts are integers):

- ``version`` (1), ``name``, ``description``; ``origin``, ``aircraft``, ``altitude_m``,
  ``separation_band_m`` as in a scenario file (copied into every encounter);
- ``mission``: ``legs``, ``leg_length_m``, ``turn_deg`` (the magnitude of each turn; its side is
  a fair coin), ``duration_factor`` and ``duration_margin_s`` (``duration_s`` = factor x the
  nominal flight time + margin);
- ``traffic``: ``count``; ``dense`` {``probability``, ``count``} (the dense class);
  ``clear`` {``probability``, ``miss_distance_m``} (the clear class: every intruder passes
  wide, for the nuisance rate); per intruder ``speed_m_s``, ``approach_deg`` (intruder course
  minus ownship course at the closest approach: 0 overtaking/overtaken, 180 head-on),
  ``miss_distance_m`` (horizontal, on the nominal path, unmitigated), ``cpa_start_s`` and
  ``cpa_end_margin_s`` (closest approaches are drawn uniformly in [cpa_start_s, nominal time -
  cpa_end_margin_s]), ``vertical_offset_m``, ``lead_time_s`` (appearance = closest approach -
  lead, floored at 0), ``min_relative_speed_m_s`` (slower relative motion is redrawn);
- ``sensing``: ``range_m``, ``adsb_rate_hz``; ``imperfect_probability`` and, for those
  encounters, ``position_noise_m``, ``velocity_noise_m_s``, ``latency_s``, ``dropout_prob``;
- ``wind``: ``probability``, ``speed_m_s`` (direction uniform);
- ``zones``: ``probability``, ``count``, ``radius_m`` (a circle's radius, a rectangle's half
  size), ``polygon_probability``, ``clearance_m`` (zone edge to the nominal path),
  ``waypoint_clearance_m`` (zone edge to every waypoint).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mission.frames import GeoOrigin
from mission.scenario_schema import _V, _load_yaml
from mission.scenario_types import AircraftSpec, ScenarioError

__all__ = [
    "MODEL_VERSION",
    "EncounterModelError",
    "Range",
    "EncounterModel",
    "load_model",
    "parse_model",
    "default_model_path",
]

MODEL_VERSION = 1


class EncounterModelError(ScenarioError):
    """A model file that fails the schema. ``.path``: the file; ``.field``: the field path."""


class _MV(_V):
    def fail(self, field: str, reason: str) -> EncounterModelError:
        return EncounterModelError(self.display, field, reason)


@dataclass(frozen=True)
class Range:
    """A uniform distribution on [lo, hi] (``lo == hi``: a constant)."""

    lo: float
    hi: float


@dataclass(frozen=True)
class EncounterModel:
    """A validated model file; the fields mirror the file's sections (see module docstring)."""

    version: int
    name: str
    description: str
    origin: GeoOrigin
    aircraft: AircraftSpec
    altitude_m: float
    separation_band_m: float
    legs: tuple[int, int]
    leg_length_m: Range
    turn_deg: Range
    duration_factor: float
    duration_margin_s: float
    count: tuple[int, int]
    dense_probability: float
    dense_count: tuple[int, int]
    clear_probability: float
    clear_miss_distance_m: Range
    speed_m_s: Range
    approach_deg: Range
    miss_distance_m: Range
    cpa_start_s: float
    cpa_end_margin_s: float
    vertical_offset_m: Range
    lead_time_s: Range
    min_relative_speed_m_s: float
    sensing_range_m: Range
    adsb_rate_hz: Range
    imperfect_probability: float
    position_noise_m: Range
    velocity_noise_m_s: Range
    latency_s: Range
    dropout_prob: Range
    wind_probability: float
    wind_speed_m_s: Range
    zone_probability: float
    zone_count: tuple[int, int]
    zone_radius_m: Range
    polygon_probability: float
    zone_clearance_m: Range
    waypoint_clearance_m: float
    path: str | None = None


_TOP = {
    "version",
    "name",
    "description",
    "origin",
    "aircraft",
    "altitude_m",
    "separation_band_m",
    "mission",
    "traffic",
    "sensing",
    "wind",
    "zones",
}
_MISSION = {"legs", "leg_length_m", "turn_deg", "duration_factor", "duration_margin_s"}
_TRAFFIC = {
    "count",
    "dense",
    "clear",
    "speed_m_s",
    "approach_deg",
    "miss_distance_m",
    "cpa_start_s",
    "cpa_end_margin_s",
    "vertical_offset_m",
    "lead_time_s",
    "min_relative_speed_m_s",
}
_SENSING = {
    "range_m",
    "adsb_rate_hz",
    "imperfect_probability",
    "position_noise_m",
    "velocity_noise_m_s",
    "latency_s",
    "dropout_prob",
}
_WIND = {"probability", "speed_m_s"}
_ZONES = {
    "probability",
    "count",
    "radius_m",
    "polygon_probability",
    "clearance_m",
    "waypoint_clearance_m",
}


def _range(v: _MV, raw: Any, field: str, lo: float | None = None, hi: float | None = None):
    d = v.mapping(raw, field, {"min", "max"}, {"min", "max"})
    a = v.number(d["min"], field + ".min", lo=lo, hi=hi)
    b = v.number(d["max"], field + ".max", lo=lo, hi=hi)
    if a > b:
        raise v.fail(field, f"min {a:g} > max {b:g} (empty range)")
    return Range(a, b)


def _irange(v: _MV, raw: Any, field: str, lo: int, hi: int) -> tuple[int, int]:
    d = v.mapping(raw, field, {"min", "max"}, {"min", "max"})
    a = v.integer(d["min"], field + ".min", lo, hi)
    b = v.integer(d["max"], field + ".max", lo, hi)
    if a > b:
        raise v.fail(field, f"min {a} > max {b} (empty range)")
    return a, b


def _prob(v: _MV, raw: Any, field: str) -> float:
    return v.number(raw, field, lo=0.0, hi=1.0)


def parse_model(data: Any, display: str = "<model>", path: str | None = None) -> EncounterModel:
    """Validate an already-parsed model mapping (``display`` names it in errors)."""
    from mission.scenario_schema import _aircraft, _origin

    v = _MV(display)
    d = v.mapping(data, "", _TOP, _TOP)
    ver = d["version"]
    if isinstance(ver, bool) or not isinstance(ver, int) or ver != MODEL_VERSION:
        raise v.fail("version", f"unsupported version {ver!r} (this build reads {MODEL_VERSION})")
    name = v.string(d["name"], "name", max_len=40)
    if not all(c.isalnum() or c in "-_" for c in name):
        raise v.fail("name", f"must be letters, digits, '-' or '_' (it names files), got {name!r}")
    desc = d["description"]
    if not isinstance(desc, str):
        raise v.fail("description", "must be a string")
    aircraft = _aircraft(v, d["aircraft"])
    band = v.positive(d["separation_band_m"], "separation_band_m")
    m = v.mapping(d["mission"], "mission", _MISSION, _MISSION)
    t = v.mapping(d["traffic"], "traffic", _TRAFFIC, _TRAFFIC)
    dense = v.mapping(
        t["dense"], "traffic.dense", {"probability", "count"}, {"probability", "count"}
    )
    clear = v.mapping(
        t["clear"],
        "traffic.clear",
        {"probability", "miss_distance_m"},
        {"probability", "miss_distance_m"},
    )
    s = v.mapping(d["sensing"], "sensing", _SENSING, _SENSING)
    w = v.mapping(d["wind"], "wind", _WIND, _WIND)
    z = v.mapping(d["zones"], "zones", _ZONES, _ZONES)
    r_safe = aircraft.safe_radius_m
    count = _irange(v, t["count"], "traffic.count", 0, 50)
    dense_count = _irange(v, dense["count"], "traffic.dense.count", 1, 50)
    if dense_count[0] <= count[1]:
        raise v.fail(
            "traffic.dense.count.min",
            f"must exceed traffic.count.max ({count[1]}) so the classes are told apart",
        )
    miss = _range(v, t["miss_distance_m"], "traffic.miss_distance_m", lo=0.0)
    if miss.hi >= r_safe:
        raise v.fail(
            "traffic.miss_distance_m.max",
            f"must be under aircraft.safe_radius_m ({r_safe:g}): every intruder conflicts",
        )
    vert = _range(v, t["vertical_offset_m"], "traffic.vertical_offset_m")
    if max(abs(vert.lo), abs(vert.hi)) >= band:
        raise v.fail(
            "traffic.vertical_offset_m",
            f"must stay inside the separation band (|offset| < {band:g}) to conflict",
        )
    clear_miss = _range(v, clear["miss_distance_m"], "traffic.clear.miss_distance_m", lo=0.0)
    if clear_miss.lo < r_safe:
        raise v.fail(
            "traffic.clear.miss_distance_m.min",
            f"must be at least aircraft.safe_radius_m ({r_safe:g}): the clear class passes wide",
        )
    return EncounterModel(
        version=ver,
        name=name,
        description=desc,
        origin=_origin(v, d["origin"]),
        aircraft=aircraft,
        altitude_m=v.number(d["altitude_m"], "altitude_m", lo=0.0, lo_open=True, hi=10000.0),
        separation_band_m=band,
        legs=_irange(v, m["legs"], "mission.legs", 1, 10),
        leg_length_m=_range(v, m["leg_length_m"], "mission.leg_length_m", lo=100.0, hi=1e5),
        turn_deg=_range(v, m["turn_deg"], "mission.turn_deg", lo=0.0, hi=150.0),
        duration_factor=v.number(m["duration_factor"], "mission.duration_factor", lo=1.0, hi=10),
        duration_margin_s=v.nonneg(m["duration_margin_s"], "mission.duration_margin_s"),
        count=count,
        dense_probability=_prob(v, dense["probability"], "traffic.dense.probability"),
        dense_count=dense_count,
        clear_probability=_prob(v, clear["probability"], "traffic.clear.probability"),
        clear_miss_distance_m=clear_miss,
        speed_m_s=_range(v, t["speed_m_s"], "traffic.speed_m_s", lo=1.0, hi=400.0),
        approach_deg=_range(v, t["approach_deg"], "traffic.approach_deg", lo=-180.0, hi=180.0),
        miss_distance_m=miss,
        cpa_start_s=v.nonneg(t["cpa_start_s"], "traffic.cpa_start_s"),
        cpa_end_margin_s=v.nonneg(t["cpa_end_margin_s"], "traffic.cpa_end_margin_s"),
        vertical_offset_m=vert,
        lead_time_s=_range(v, t["lead_time_s"], "traffic.lead_time_s", lo=0.0),
        min_relative_speed_m_s=v.nonneg(
            t["min_relative_speed_m_s"], "traffic.min_relative_speed_m_s"
        ),
        sensing_range_m=_range(v, s["range_m"], "sensing.range_m", lo=1.0),
        adsb_rate_hz=_range(v, s["adsb_rate_hz"], "sensing.adsb_rate_hz", lo=0.1, hi=50.0),
        imperfect_probability=_prob(v, s["imperfect_probability"], "sensing.imperfect_probability"),
        position_noise_m=_range(v, s["position_noise_m"], "sensing.position_noise_m", lo=0.0),
        velocity_noise_m_s=_range(v, s["velocity_noise_m_s"], "sensing.velocity_noise_m_s", lo=0.0),
        latency_s=_range(v, s["latency_s"], "sensing.latency_s", lo=0.0, hi=10.0),
        dropout_prob=_range(v, s["dropout_prob"], "sensing.dropout_prob", lo=0.0, hi=0.99),
        wind_probability=_prob(v, w["probability"], "wind.probability"),
        wind_speed_m_s=_range(v, w["speed_m_s"], "wind.speed_m_s", lo=0.0, hi=40.0),
        zone_probability=_prob(v, z["probability"], "zones.probability"),
        zone_count=_irange(v, z["count"], "zones.count", 1, 10),
        zone_radius_m=_range(v, z["radius_m"], "zones.radius_m", lo=1.0),
        polygon_probability=_prob(v, z["polygon_probability"], "zones.polygon_probability"),
        zone_clearance_m=_range(v, z["clearance_m"], "zones.clearance_m", lo=0.0),
        waypoint_clearance_m=v.nonneg(z["waypoint_clearance_m"], "zones.waypoint_clearance_m"),
        path=path,
    )


def load_model(path: str | Path) -> EncounterModel:
    """Load and validate a model file (YAML or JSON)."""
    display = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise EncounterModelError(display, "", f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise EncounterModelError(display, "", f"not UTF-8 text: {exc}") from exc
    try:
        data = _load_yaml(text, display)
    except ScenarioError as exc:
        raise EncounterModelError(display, exc.field, exc.reason) from exc
    return parse_model(data, display, str(Path(path).resolve()))


def default_model_path() -> Path:
    """The shipped default model, ``mission/encounter_models/default.yaml``."""
    return Path(__file__).resolve().parent / "encounter_models" / "default.yaml"
