"""Scenario format v1 schema: YAML text or a parsed mapping -> a validated Scenario.

Input: text (YAML; JSON is valid YAML) or an already-parsed mapping, plus the name to show
in errors and the directory that resolves a relative ``mission_file``. Output: a frozen
:class:`mission.scenario_types.Scenario`. Stateless. Rejects unknown keys, missing required
fields, wrong types, NaN/inf, out-of-range values (negative radii, speeds, rates), polygons
with fewer than 3 points or crossing edges, traffic with no (or two) motions, missions with
fewer than 2 waypoints, zones containing a waypoint, fault windows outside the flight or
naming an unknown intruder, and unsupported versions, raising
:class:`ScenarioError` whose message names the file and the field path. The keys and their
defaults are listed in :mod:`mission.scenario`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mission.frames import GeoOrigin
from mission.scenario_types import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    MAX_INTRUDER_SPEED_M_S,
    SCENARIO_VERSION,
    AdsbDropout,
    AircraftSpec,
    AutopilotReboot,
    CompanionKill,
    FaultsSpec,
    GpsGlitch,
    LinkFaults,
    LinkImpairment,
    Scenario,
    ScenarioError,
    ScenarioWaypoint,
    SensingSpec,
    TimeWindow,
    TrackPoint,
    TrafficSpec,
    WindSpec,
)
from mission.zones import CircleZone, PolygonZone, polygon_area_m2, polygon_is_simple

__all__ = ["parse_scenario", "parse_scenario_text"]

# --------------------------------------------------------------------------- YAML


class _StrictLoader(yaml.SafeLoader):
    """safe_load semantics, but duplicate mapping keys are an error."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False):
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (line {mark.line + 1})", mark
            )
        seen[key] = loader.construct_object(value_node, deep=deep)
    return seen


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _load_yaml(text: str, display: str) -> Any:
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(display, "", f"invalid YAML: {where}{problem}") from exc


# --------------------------------------------------------------------------- schema helpers


class _V:
    """Validation context: the file's display name and helpers that raise ScenarioError."""

    def __init__(self, display: str) -> None:
        self.display = display

    def fail(self, field: str, reason: str) -> ScenarioError:
        return ScenarioError(self.display, field, reason)

    def mapping(self, value: Any, field: str, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(value, dict):
            raise self.fail(field or "(top level)", f"must be a mapping, got {_tn(value)}")
        for key in value:
            if not isinstance(key, str) or key not in allowed:
                raise self.fail(
                    _join(field, str(key)), f"unknown key (allowed: {', '.join(sorted(allowed))})"
                )
        for key in sorted(required):
            if key not in value or value[key] is None:
                raise self.fail(_join(field, key), "required field missing")
        return value

    def number(
        self,
        value: Any,
        field: str,
        *,
        lo: float | None = None,
        lo_open: bool = False,
        hi: float | None = None,
        hi_open: bool = False,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(field, f"must be a finite number, got {value!r} ({_tn(value)})")
        x = float(value)
        if not math.isfinite(x):
            raise self.fail(field, f"must be a finite number, got {x!r}")
        if lo is not None and (x <= lo if lo_open else x < lo):
            raise self.fail(field, f"must be {'>' if lo_open else '>='} {lo:g}, got {x:g}")
        if hi is not None and (x >= hi if hi_open else x > hi):
            raise self.fail(field, f"must be {'<' if hi_open else '<='} {hi:g}, got {x:g}")
        return x

    def probability(self, value: Any, field: str) -> float:
        x = self.number(value, field)
        if not 0.0 <= x <= 1.0:
            raise self.fail(field, f"must be in [0, 1], got {x:g}")
        return x

    def positive(self, value: Any, field: str) -> float:
        return self.number(value, field, lo=0.0, lo_open=True)

    def nonneg(self, value: Any, field: str) -> float:
        return self.number(value, field, lo=0.0)

    def integer(self, value: Any, field: str, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(field, f"must be an integer, got {value!r} ({_tn(value)})")
        if not lo <= value <= hi:
            raise self.fail(field, f"must be in [{lo}, {hi}], got {value}")
        return value

    def string(self, value: Any, field: str, max_len: int | None = None) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(field, f"must be a non-empty string, got {value!r}")
        if max_len is not None and len(value) > max_len:
            raise self.fail(field, f"must be at most {max_len} characters, got {len(value)}")
        return value

    def sequence(self, value: Any, field: str) -> list:
        if not isinstance(value, list):
            raise self.fail(field, f"must be a list, got {_tn(value)}")
        return value


def _tn(value: Any) -> str:
    return "null" if value is None else type(value).__name__


def _join(field: str, key: str) -> str:
    return f"{field}.{key}" if field else key


# --------------------------------------------------------------------------- sections

_TOP_KEYS = {
    "version",
    "name",
    "description",
    "origin",
    "aircraft",
    "altitude_m",
    "mission",
    "mission_file",
    "no_fly_zones",
    "traffic",
    "sensing",
    "wind",
    "duration_s",
    "separation_band_m",
    "faults",
}
_TOP_REQUIRED = {"version", "name", "origin", "aircraft", "altitude_m", "duration_s"}


def _origin(v: _V, raw: Any) -> GeoOrigin:
    d = v.mapping(raw, "origin", {"lat_deg", "lon_deg", "alt_amsl_m"}, {"lat_deg", "lon_deg"})
    lat = v.number(d["lat_deg"], "origin.lat_deg", lo=-90.0, hi=90.0)
    lon = v.number(d["lon_deg"], "origin.lon_deg", lo=-180.0, hi=180.0)
    alt = v.number(d.get("alt_amsl_m", 0.0), "origin.alt_amsl_m", lo=-500.0, hi=10000.0)
    return GeoOrigin(lat, lon, alt)


def _aircraft(v: _V, raw: Any) -> AircraftSpec:
    keys = {"model", "airspeed_m_s", "min_turn_radius_m", "safe_radius_m"}
    d = v.mapping(raw, "aircraft", keys, keys - {"model"})
    return AircraftSpec(
        model=v.string(d.get("model", "J3Cub"), "aircraft.model"),
        airspeed_m_s=v.positive(d["airspeed_m_s"], "aircraft.airspeed_m_s"),
        min_turn_radius_m=v.positive(d["min_turn_radius_m"], "aircraft.min_turn_radius_m"),
        safe_radius_m=v.positive(d["safe_radius_m"], "aircraft.safe_radius_m"),
    )


def _waypoints(v: _V, raw: Any) -> tuple[ScenarioWaypoint, ...]:
    items = v.sequence(raw, "mission")
    out = []
    for i, item in enumerate(items):
        f = f"mission[{i}]"
        d = v.mapping(
            item,
            f,
            {"north_m", "east_m", "yaw_deg", "acceptance_radius_m"},
            {"north_m", "east_m"},
        )
        yaw = d.get("yaw_deg")
        out.append(
            ScenarioWaypoint(
                north_m=v.number(d["north_m"], f + ".north_m"),
                east_m=v.number(d["east_m"], f + ".east_m"),
                yaw_deg=None if yaw is None else v.number(yaw, f + ".yaw_deg", lo=-360, hi=360),
                acceptance_radius_m=v.positive(
                    d.get("acceptance_radius_m", DEFAULT_ACCEPTANCE_RADIUS_M),
                    f + ".acceptance_radius_m",
                ),
            )
        )
    return tuple(out)


def _check_mission(v: _V, mission: tuple[ScenarioWaypoint, ...], field: str) -> None:
    if len(mission) < 2:
        raise v.fail(field, f"needs at least 2 waypoints (start and goal), got {len(mission)}")
    for i in range(1, len(mission)):
        a, b = mission[i - 1], mission[i]
        if math.hypot(b.north_m - a.north_m, b.east_m - a.east_m) < 1.0:
            raise v.fail(f"{field}[{i}]", f"coincides with {field}[{i - 1}] (< 1 m apart)")


def _zones(v: _V, raw: Any) -> tuple[CircleZone | PolygonZone, ...]:
    out: list[CircleZone | PolygonZone] = []
    for i, item in enumerate(v.sequence(raw, "no_fly_zones")):
        f = f"no_fly_zones[{i}]"
        d = v.mapping(item, f, {"circle", "polygon"}, set())
        if len(d) != 1:
            raise v.fail(f, "must have exactly one of: circle, polygon")
        if "circle" in d:
            c = v.mapping(
                d["circle"], f + ".circle", {"north_m", "east_m", "radius_m"},
                {"north_m", "east_m", "radius_m"},
            )  # fmt: skip
            out.append(
                CircleZone(
                    v.number(c["north_m"], f + ".circle.north_m"),
                    v.number(c["east_m"], f + ".circle.east_m"),
                    v.positive(c["radius_m"], f + ".circle.radius_m"),
                )
            )
        else:
            pts = v.sequence(d["polygon"], f + ".polygon")
            if len(pts) < 3:
                raise v.fail(f + ".polygon", f"needs at least 3 points, got {len(pts)}")
            verts = []
            for j, p in enumerate(pts):
                pf = f"{f}.polygon[{j}]"
                if not isinstance(p, list) or len(p) != 2:
                    raise v.fail(pf, f"must be a [north_m, east_m] pair, got {p!r}")
                verts.append((v.number(p[0], pf + "[0]"), v.number(p[1], pf + "[1]")))
            if abs(polygon_area_m2(np.array(verts))) < 1.0:
                raise v.fail(f + ".polygon", "is degenerate (area < 1 m^2)")
            if not polygon_is_simple(verts):
                raise v.fail(f + ".polygon", "edges cross or touch (polygon must be simple)")
            out.append(PolygonZone(tuple(verts)))
    return tuple(out)


def _traffic(v: _V, raw: Any, altitude_m: float) -> tuple[TrafficSpec, ...]:
    out = []
    seen: dict[int, int] = {}
    keys = {"icao", "callsign", "appear_s", "disappear_s", "start", "velocity", "track"}
    for i, item in enumerate(v.sequence(raw, "traffic")):
        f = f"traffic[{i}]"
        d = v.mapping(item, f, keys, {"icao"})
        icao = v.integer(d["icao"], f + ".icao", 1, 0xFFFFFF)
        if icao in seen:
            raise v.fail(f + ".icao", f"duplicate of traffic[{seen[icao]}].icao ({icao:#08x})")
        seen[icao] = i
        callsign = v.string(d.get("callsign", f"TRF{i + 1}"), f + ".callsign", max_len=8)
        if not (callsign.isascii() and callsign.isprintable()):
            raise v.fail(f + ".callsign", f"must be printable ASCII, got {callsign!r}")
        appear = v.nonneg(d.get("appear_s", 0.0), f + ".appear_s")
        disappear = d.get("disappear_s")
        if disappear is not None:
            disappear = v.number(disappear, f + ".disappear_s", lo=appear, lo_open=True)
        has_cv = d.get("start") is not None or d.get("velocity") is not None
        has_track = d.get("track") is not None
        if has_cv and has_track:
            raise v.fail(f, "give either start + velocity or track, not both")
        if not has_cv and not has_track:
            raise v.fail(f, "no motion given: give start + velocity, or track")
        start = vel = None
        track: tuple[TrackPoint, ...] = ()
        if has_cv:
            for k in ("start", "velocity"):
                if d.get(k) is None:
                    raise v.fail(
                        f"{f}.{k}", "required field missing (start and velocity go together)"
                    )
            s = v.mapping(
                d["start"], f + ".start", {"north_m", "east_m", "alt_m"}, {"north_m", "east_m"}
            )
            alt = v.number(s.get("alt_m", altitude_m), f + ".start.alt_m")
            start = (
                v.number(s["north_m"], f + ".start.north_m"),
                v.number(s["east_m"], f + ".start.east_m"),
                -alt,
            )
            vd = v.mapping(
                d["velocity"], f + ".velocity", {"north_m_s", "east_m_s", "up_m_s"},
                {"north_m_s", "east_m_s"},
            )  # fmt: skip
            vel = (
                v.number(vd["north_m_s"], f + ".velocity.north_m_s"),
                v.number(vd["east_m_s"], f + ".velocity.east_m_s"),
                -v.number(vd.get("up_m_s", 0.0), f + ".velocity.up_m_s"),
            )
            speed = math.sqrt(sum(c * c for c in vel))
            if speed > MAX_INTRUDER_SPEED_M_S:
                raise v.fail(
                    f + ".velocity", f"speed {speed:.1f} m/s exceeds {MAX_INTRUDER_SPEED_M_S:g}"
                )
        else:
            pts = v.sequence(d["track"], f + ".track")
            if len(pts) < 2:
                raise v.fail(f + ".track", f"needs at least 2 points, got {len(pts)}")
            tp = []
            for j, p in enumerate(pts):
                pf = f"{f}.track[{j}]"
                q = v.mapping(
                    p, pf, {"t_s", "north_m", "east_m", "alt_m"}, {"t_s", "north_m", "east_m"}
                )
                t = v.nonneg(q["t_s"], pf + ".t_s")
                if tp and t <= tp[-1].t_s:
                    raise v.fail(pf + ".t_s", f"must increase (previous {tp[-1].t_s:g}, got {t:g})")
                tp.append(
                    TrackPoint(
                        t,
                        v.number(q["north_m"], pf + ".north_m"),
                        v.number(q["east_m"], pf + ".east_m"),
                        v.number(q.get("alt_m", altitude_m), pf + ".alt_m"),
                    )
                )
                if j:
                    a, b = tp[-2], tp[-1]
                    dist = math.dist((a.north_m, a.east_m, a.alt_m), (b.north_m, b.east_m, b.alt_m))
                    if dist / (b.t_s - a.t_s) > MAX_INTRUDER_SPEED_M_S:
                        raise v.fail(pf, f"implies a speed over {MAX_INTRUDER_SPEED_M_S:g} m/s")
            track = tuple(tp)
        out.append(TrafficSpec(icao, callsign, appear, disappear, start, vel, track))
    return tuple(out)


def _sensing(v: _V, raw: Any) -> SensingSpec:
    keys = {
        "range_m",
        "adsb_rate_hz",
        "position_noise_m",
        "velocity_noise_m_s",
        "latency_s",
        "dropout_prob",
        "seed",
    }
    d = v.mapping(raw, "sensing", keys, set())
    dflt = SensingSpec()
    return SensingSpec(
        range_m=v.positive(d.get("range_m", dflt.range_m), "sensing.range_m"),
        adsb_rate_hz=v.number(
            d.get("adsb_rate_hz", dflt.adsb_rate_hz),
            "sensing.adsb_rate_hz",
            lo=0.0,
            lo_open=True,
            hi=50.0,
        ),  # fmt: skip
        position_noise_m=v.nonneg(d.get("position_noise_m", 0.0), "sensing.position_noise_m"),
        velocity_noise_m_s=v.nonneg(d.get("velocity_noise_m_s", 0.0), "sensing.velocity_noise_m_s"),
        latency_s=v.number(d.get("latency_s", 0.0), "sensing.latency_s", lo=0.0, hi=10.0),
        dropout_prob=v.number(
            d.get("dropout_prob", 0.0), "sensing.dropout_prob", lo=0.0, hi=1.0, hi_open=True
        ),
        seed=v.integer(d.get("seed", 0), "sensing.seed", 0, 2**63 - 1),
    )


def _wind(v: _V, raw: Any) -> WindSpec:
    d = v.mapping(raw, "wind", {"north_m_s", "east_m_s"}, set())
    return WindSpec(
        v.number(d.get("north_m_s", 0.0), "wind.north_m_s", lo=-60.0, hi=60.0),
        v.number(d.get("east_m_s", 0.0), "wind.east_m_s", lo=-60.0, hi=60.0),
    )


_IMPAIRMENT_KEYS = ("loss", "delay_s", "jitter_s", "duplicate", "reorder")
_MAX_DELAY_S = 10.0


def _impairment(v: _V, d: dict, field: str, base: LinkImpairment) -> LinkImpairment:
    """The impairment keys of mapping ``d`` (validated at ``field``) over ``base``."""
    values = dict(vars(base))
    for key in _IMPAIRMENT_KEYS:
        if d.get(key) is None:
            continue
        f = _join(field, key)
        if key in ("delay_s", "jitter_s"):
            values[key] = v.number(d[key], f, lo=0.0, hi=_MAX_DELAY_S)
        else:
            values[key] = v.probability(d[key], f)
    return LinkImpairment(**values)


def _window(v: _V, raw: Any, field: str, extra: set[str], duration_s: float) -> dict:
    """A mapping with ``start_s`` (in [0, the flight's duration)) and ``duration_s`` (> 0)
    plus the ``extra`` keys; returns the mapping with ``window`` set to the TimeWindow."""
    d = v.mapping(raw, field, {"start_s", "duration_s"} | extra, {"start_s", "duration_s"})
    start = v.number(d["start_s"], field + ".start_s", lo=0.0, hi=duration_s, hi_open=True)
    length = v.positive(d["duration_s"], field + ".duration_s")
    return {**d, "window": TimeWindow(start, length)}


def _at(v: _V, raw: Any, field: str, duration_s: float) -> float:
    return v.number(raw, field, lo=0.0, lo_open=True, hi=duration_s, hi_open=True)


def _faults(v: _V, raw: Any, traffic: tuple[TrafficSpec, ...], sensing: SensingSpec,
            duration_s: float) -> FaultsSpec:  # fmt: skip
    keys = {"seed", "link", "adsb_dropouts", "gps_glitch", "autopilot_reboot", "companion_kill"}
    d = v.mapping(raw, "faults", keys, set())
    seed = v.integer(d.get("seed", sensing.seed), "faults.seed", 0, 2**63 - 1)
    link = LinkFaults()
    if d.get("link") is not None:
        lk = v.mapping(
            d["link"], "faults.link",
            set(_IMPAIRMENT_KEYS) | {"to_vehicle", "from_vehicle", "blackouts"}, set(),
        )  # fmt: skip
        both = _impairment(v, lk, "faults.link", LinkImpairment())
        per = {}
        for direction in ("to_vehicle", "from_vehicle"):
            f = f"faults.link.{direction}"
            sub = v.mapping(lk.get(direction) or {}, f, set(_IMPAIRMENT_KEYS), set())
            per[direction] = _impairment(v, sub, f, both)
        blackouts = tuple(
            _window(v, item, f"faults.link.blackouts[{i}]", set(), duration_s)["window"]
            for i, item in enumerate(v.sequence(lk.get("blackouts") or [], "faults.link.blackouts"))
        )
        link = LinkFaults(per["to_vehicle"], per["from_vehicle"], blackouts)
    icaos = {t.icao for t in traffic}
    dropouts = []
    for i, item in enumerate(v.sequence(d.get("adsb_dropouts") or [], "faults.adsb_dropouts")):
        f = f"faults.adsb_dropouts[{i}]"
        w = _window(v, item, f, {"icao"}, duration_s)
        icao = w.get("icao", "all")
        if icao == "all" or icao is None:
            icao = None
        else:
            icao = v.integer(icao, f + ".icao", 1, 0xFFFFFF)
            if icao not in icaos:
                raise v.fail(f + ".icao", f"no intruder has icao {icao:#08x} (use one of "
                             f"traffic[].icao, or 'all')")  # fmt: skip
        dropouts.append(AdsbDropout(w["window"], icao))
    glitch = None
    if d.get("gps_glitch") is not None:
        f = "faults.gps_glitch"
        w = _window(v, d["gps_glitch"], f, {"north_m", "east_m"}, duration_s)
        north = v.number(w.get("north_m", 0.0), f + ".north_m", lo=-10000.0, hi=10000.0)
        east = v.number(w.get("east_m", 0.0), f + ".east_m", lo=-10000.0, hi=10000.0)
        if north == 0.0 and east == 0.0:
            raise v.fail(f, "needs a non-zero offset (north_m and/or east_m)")
        glitch = GpsGlitch(w["window"], north, east)
    reboot = None
    if d.get("autopilot_reboot") is not None:
        f = "faults.autopilot_reboot"
        r = v.mapping(d["autopilot_reboot"], f, {"at_s"}, {"at_s"})
        reboot = AutopilotReboot(_at(v, r["at_s"], f + ".at_s", duration_s))
    kill = None
    if d.get("companion_kill") is not None:
        f = "faults.companion_kill"
        k = v.mapping(d["companion_kill"], f, {"at_s", "restart_after_s"}, {"at_s"})
        after = k.get("restart_after_s")
        kill = CompanionKill(
            _at(v, k["at_s"], f + ".at_s", duration_s),
            None if after is None else v.positive(after, f + ".restart_after_s"),
        )
    return FaultsSpec(seed, link, tuple(dropouts), glitch, reboot, kill)


def _mission_from_file(v: _V, ref: Any, base: Path | None, origin: GeoOrigin):
    from mission.files import MissionFileError, read_mission_file, waypoints_ne

    rel = v.string(ref, "mission_file")
    p = Path(rel)
    if not p.is_absolute():
        if base is None:
            raise v.fail("mission_file", "a relative path needs a scenario file to resolve it")
        p = base / p
    if p.suffix.lower() not in (".plan", ".waypoints"):
        raise v.fail("mission_file", f"must be a .plan or .waypoints file, got {rel!r}")
    try:
        plan = read_mission_file(p)
    except MissionFileError as exc:
        raise v.fail("mission_file", str(exc)) from exc
    except OSError as exc:
        raise v.fail("mission_file", f"cannot read {str(p)!r}: {exc.strerror or exc}") from exc
    return tuple(
        ScenarioWaypoint(n, e, None, DEFAULT_ACCEPTANCE_RADIUS_M)
        for n, e in waypoints_ne(plan, origin)
    )


# --------------------------------------------------------------------------- entry points


def parse_scenario(
    data: Any,
    display: str = "<scenario>",
    base_dir: Path | None = None,
    path: str | None = None,
) -> Scenario:
    """Validate an already-parsed mapping (``display`` names it in errors; ``base_dir``
    resolves a relative ``mission_file``; ``path`` is recorded as ``Scenario.path``)."""
    v = _V(display)
    d = v.mapping(data, "", _TOP_KEYS, _TOP_REQUIRED)
    version = d["version"]
    if isinstance(version, bool) or not isinstance(version, int) or version != SCENARIO_VERSION:
        raise v.fail(
            "version", f"unsupported version {version!r} (this build reads {SCENARIO_VERSION})"
        )
    name = v.string(d["name"], "name")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise v.fail("description", f"must be a string, got {_tn(description)}")
    origin = _origin(v, d["origin"])
    aircraft = _aircraft(v, d["aircraft"])
    altitude = v.number(d["altitude_m"], "altitude_m", lo=0.0, lo_open=True, hi=10000.0)
    has_inline = d.get("mission") is not None
    has_file = d.get("mission_file") is not None
    if has_inline == has_file:
        raise v.fail("mission", "give exactly one of mission (inline waypoints) or mission_file")
    if has_inline:
        mission = _waypoints(v, d["mission"])
        _check_mission(v, mission, "mission")
    else:
        mission = _mission_from_file(v, d["mission_file"], base_dir, origin)
        _check_mission(v, mission, "mission_file")
    zones = _zones(v, d.get("no_fly_zones") or [])
    wp = np.array([[w.north_m, w.east_m] for w in mission])
    for i, z in enumerate(zones):
        inside = np.flatnonzero(z.contains(wp))
        if inside.size:
            raise v.fail(
                f"no_fly_zones[{i}]", f"contains mission waypoint {int(inside[0])} (infeasible)"
            )
    traffic = _traffic(v, d.get("traffic") or [], altitude)
    sensing = _sensing(v, d.get("sensing") if d.get("sensing") is not None else {})
    wind = _wind(v, d.get("wind") if d.get("wind") is not None else {})
    duration = v.number(d["duration_s"], "duration_s", lo=0.0, lo_open=True, hi=86400.0)
    band = v.positive(d.get("separation_band_m", 30.0), "separation_band_m")
    faults = None
    if d.get("faults") is not None:
        faults = _faults(v, d["faults"], traffic, sensing, duration)
    return Scenario(
        version=version,
        name=name,
        origin=origin,
        aircraft=aircraft,
        altitude_m=altitude,
        mission=mission,
        no_fly_zones=zones,
        traffic=traffic,
        sensing=sensing,
        wind=wind,
        duration_s=duration,
        separation_band_m=band,
        description=description,
        path=path,
        faults=faults,
    )


def parse_scenario_text(
    text: str, display: str, base_dir: Path | None = None, path: str | None = None
) -> Scenario:
    """Parse and validate scenario YAML/JSON text."""
    return parse_scenario(_load_yaml(text, display), display, base_dir, path)
