"""Scenario files, format version 1: load, validate, and the built-in library.

Input: a YAML file (JSON is valid YAML), parsed with ``yaml.safe_load`` semantics (plus a
duplicate-key check). Output: a frozen :class:`Scenario`. Stateless. Every problem raises
:class:`ScenarioError` naming the file and the field path, e.g.
``head-on.yaml: traffic[0].velocity.north_m_s: must be a finite number, got nan``.

Conventions (the schema below is the authority; see ``mission/scenarios/*.yaml``):

- Local frame NED about ``origin``; files give altitudes *up* (``alt_m`` above the origin).
- ``mission[0]`` is the start: the aircraft begins there, airborne at ``altitude_m``, flying
  along ``mission[0].yaw_deg`` (or towards ``mission[1]`` when that is null). The waypoints
  to reach, in order, are ``mission[1:]``. ``acceptance_radius_m`` defaults to 50.
- ``mission_file`` (a ``.plan`` or ``.waypoints`` path relative to the scenario file) replaces
  the inline ``mission``: its home (seq 0) becomes ``mission[0]`` and each NAV_WAYPOINT item
  a waypoint, converted to local NED with the scenario origin (file altitudes are ignored:
  the scenario flies at ``altitude_m``).
- Traffic moves either at constant velocity — ``start`` is its position at ``appear_s`` and
  ``velocity`` its NED-with-up velocity — or along a piecewise-linear ``track`` of
  ``{t_s, north_m, east_m, alt_m}`` points (present only within the track's time span).
  ``alt_m`` defaults to the scenario ``altitude_m``. An intruder is present for
  ``appear_s <= t < disappear_s`` (``disappear_s`` null = forever).

Top-level keys: version (1), name, origin {lat_deg, lon_deg, alt_amsl_m=0}, aircraft {model=J3Cub,
airspeed_m_s, min_turn_radius_m, safe_radius_m}, altitude_m, mission | mission_file,
no_fly_zones [{circle: {north_m, east_m, radius_m}} | {polygon: [[n, e], ...]}], traffic
[{icao, callsign, appear_s=0, disappear_s=null, start {north_m, east_m, alt_m}, velocity
{north_m_s, east_m_s, up_m_s=0} | track [...]}], sensing {range_m=1500, adsb_rate_hz=2,
position_noise_m=0, velocity_noise_m_s=0, latency_s=0, dropout_prob=0, seed=0}, wind
{north_m_s=0, east_m_s=0}, duration_s, separation_band_m=30, description (free text),
faults (optional, below).

``faults:`` (optional; times are sim seconds from the start, windows ``{start_s, duration_s}``
with ``start_s`` inside the flight): seed (default ``sensing.seed``: the random draws of the
link impairment), link {loss, delay_s, jitter_s, duplicate, reorder (both directions),
to_vehicle {same keys}, from_vehicle {same keys} (override per direction), blackouts [windows]},
adsb_dropouts [{icao (a traffic icao, or all; default all), start_s, duration_s}], gps_glitch
{start_s, duration_s, north_m, east_m}, autopilot_reboot {at_s}, companion_kill {at_s,
restart_after_s=null}. The SITL applies all but the companion kill (:mod:`fdm.faults`); the
demo orchestrator applies that (:mod:`companion.demo.run`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mission.scenario_schema import parse_scenario, parse_scenario_text
from mission.scenario_types import (
    SCENARIO_VERSION,
    AircraftSpec,
    FaultsSpec,
    Scenario,
    ScenarioError,
    ScenarioWaypoint,
    SensingSpec,
    TrackPoint,
    TrafficSpec,
    WindSpec,
)
from mission.zones import CircleZone, PolygonZone

__all__ = [
    "SCENARIO_VERSION",
    "ScenarioError",
    "AircraftSpec",
    "ScenarioWaypoint",
    "CircleZone",
    "PolygonZone",
    "TrackPoint",
    "TrafficSpec",
    "SensingSpec",
    "WindSpec",
    "FaultsSpec",
    "Scenario",
    "load_scenario",
    "load_builtin",
    "builtin_names",
    "parse_scenario",
]


def load_scenario(path: str | Path, *, display: str | None = None) -> Scenario:
    """Load and validate a scenario file (YAML or JSON); ``display`` names it in errors
    (default: the path as given)."""
    display = str(path) if display is None else display
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(display, "", f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(display, "", f"not UTF-8 text: {exc}") from exc
    resolved = Path(path).resolve()
    return parse_scenario_text(text, display, resolved.parent, str(resolved))


def _builtin_dir():
    return resources.files("mission") / "scenarios"


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (``mission/scenarios/<name>.yaml``), sorted."""
    return sorted(
        p.name[: -len(".yaml")] for p in _builtin_dir().iterdir() if p.name.endswith(".yaml")
    )


def load_builtin(name: str) -> Scenario:
    """Load a built-in scenario by name (see :func:`builtin_names`)."""
    names = builtin_names()
    if name not in names:
        raise ScenarioError(
            f"{name}.yaml", "", f"no built-in scenario {name!r} (have: {', '.join(names)})"
        )
    res = _builtin_dir() / f"{name}.yaml"
    with resources.as_file(res) as p:
        return load_scenario(p, display=f"{name}.yaml")
