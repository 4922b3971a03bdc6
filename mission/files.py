"""Mission files by suffix: read, write (atomically), convert; scenario <-> mission helpers.

Formats: ``.plan`` (QGroundControl JSON: mission + geofence + rally points, see
:mod:`mission.plan_file`) and ``.waypoints`` / ``.txt`` (QGC WPL 110: mission only, see
:mod:`mission.waypoints_file`). Input: paths; output: :class:`MissionPlan` or a file.
Errors are :class:`MissionFileError` naming the file, the line or JSON path, and the
reason; on any error nothing is written (the text is formatted in memory, written to a
temporary file in the target directory and renamed over the target).

A ``.waypoints`` file cannot hold a geofence or rally points: writing a plan that has them
to one is an error unless ``allow_loss=True``.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from mission.conventions import (
    CMD_NAV_SPLINE_WAYPOINT,
    CMD_NAV_WAYPOINT,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    GLOBAL_FRAMES,
)
from mission.frames import GeoOrigin, geodetic_to_ned, ned_to_geodetic
from mission.geofence import Geofence, deg_to_e7
from mission.items import Mission, MissionItem
from mission.plan import MissionFileError, MissionPlan
from mission.plan_file import format_plan, parse_plan
from mission.waypoints_file import format_waypoints, parse_waypoints

__all__ = [
    "MissionPlan",
    "MissionFileError",
    "SUFFIXES",
    "read_mission_file",
    "write_mission_file",
    "convert",
    "waypoints_ne",
    "mission_from_scenario",
    "home_item",
]

SUFFIXES = {".plan": "plan", ".waypoints": "wpl", ".txt": "wpl"}
_WAYPOINT_COMMANDS = (CMD_NAV_WAYPOINT, CMD_NAV_SPLINE_WAYPOINT)


def _kind(path: Path) -> str:
    kind = SUFFIXES.get(path.suffix.lower())
    if kind is None:
        raise MissionFileError(
            str(path), "", f"unsupported suffix {path.suffix!r} (use .plan or .waypoints)"
        )
    return kind


def read_mission_file(path: str | Path) -> MissionPlan:
    """Read a ``.plan`` or ``.waypoints`` file (by suffix)."""
    p = Path(path)
    kind = _kind(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionFileError(str(p), "", f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise MissionFileError(str(p), "", f"not UTF-8 text: {exc.reason}") from exc
    if kind == "plan":
        return parse_plan(text, str(p))
    return MissionPlan(mission=parse_waypoints(text, str(p)))


def format_mission_file(path: str | Path, plan: MissionPlan, *, allow_loss: bool = False) -> str:
    """The text :func:`write_mission_file` would write (raises as it would)."""
    p = Path(path)
    if _kind(p) == "plan":
        return format_plan(plan, str(p))
    if not allow_loss and (plan.fence or plan.rally):
        raise MissionFileError(
            str(p),
            "",
            "a .waypoints file holds only mission items: this plan also has a geofence "
            f"({len(plan.fence.polygons)} polygons, {len(plan.fence.circles)} circles) and "
            f"{len(plan.rally)} rally points; write a .plan instead, or drop them with "
            "`swerve mission convert --mission-only`",
        )
    return format_waypoints(plan.mission)


def write_mission_file(path: str | Path, plan: MissionPlan, *, allow_loss: bool = False) -> None:
    """Write ``plan`` to ``path`` (format by suffix), atomically: all or nothing."""
    p = Path(path)
    text = format_mission_file(p, plan, allow_loss=allow_loss)
    directory = p.parent if str(p.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{p.name}.", suffix=".tmp")
    except OSError as exc:
        raise MissionFileError(str(p), "", f"cannot write: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.replace(tmp, p)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise MissionFileError(str(p), "", f"cannot write: {exc.strerror or exc}") from exc


def convert(
    in_path: str | Path,
    out_path: str | Path,
    *,
    allow_loss: bool = False,
    mission_only: bool = False,
) -> MissionPlan:
    """Read ``in_path`` and write it to ``out_path``, formats by suffix. Returns the plan read.

    ``mission_only``: write the mission items alone, without the geofence and rally points
    (the caller tells the user what was dropped: compare the returned plan's)."""
    _kind(Path(out_path))  # reject a bad output suffix before reading anything
    plan = read_mission_file(in_path)
    written = replace(plan, fence=Geofence(), rally=()) if mission_only else plan
    write_mission_file(out_path, written, allow_loss=allow_loss)
    return plan


def waypoints_ne(plan: MissionPlan, origin: GeoOrigin) -> list[tuple[float, float]]:
    """Horizontal route (north_m, east_m) about ``origin``: the home (seq 0), then every
    NAV_WAYPOINT / NAV_SPLINE_WAYPOINT item in a global frame. Other items are skipped."""
    items = plan.mission.items
    if not items:
        return []
    route = [items[0]] + [
        it for it in items[1:] if it.command in _WAYPOINT_COMMANDS and it.frame in GLOBAL_FRAMES
    ]
    lat = np.array([it.x / 1e7 for it in route])
    lon = np.array([it.y / 1e7 for it in route])
    n, e, _ = geodetic_to_ned(lat, lon, np.full(lat.shape, origin.alt_amsl_m), origin)
    return [(float(a), float(b)) for a, b in zip(np.atleast_1d(n), np.atleast_1d(e), strict=True)]


def home_item(lat_deg: float, lon_deg: float, alt_amsl_m: float) -> MissionItem:
    """Mission item seq 0 as ArduPilot keeps it: home, a NAV_WAYPOINT in MAV_FRAME_GLOBAL
    (altitude AMSL)."""
    return MissionItem(
        seq=0,
        frame=FRAME_GLOBAL,
        command=CMD_NAV_WAYPOINT,
        x=deg_to_e7(lat_deg),
        y=deg_to_e7(lon_deg),
        z=float(alt_amsl_m),
    )


def mission_from_scenario(scenario) -> Mission:
    """A scenario's waypoints as a vehicle's MAVLink mission (what the SITL serves):
    seq 0 home at ``mission[0]`` on the ground (:func:`home_item`; the AMSL altitude of that
    point of the origin's local level plane), then one NAV_WAYPOINT per ``mission[1:]``
    waypoint in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT at ``altitude_m`` above home, param2 = its
    acceptance radius."""
    origin = scenario.origin
    first = scenario.mission[0]
    lat, lon, alt = ned_to_geodetic(first.north_m, first.east_m, 0.0, origin)
    items = [home_item(float(lat), float(lon), float(alt))]
    for wp in scenario.mission[1:]:
        lat, lon, _ = ned_to_geodetic(wp.north_m, wp.east_m, 0.0, origin)
        items.append(
            MissionItem(
                seq=len(items),
                frame=FRAME_GLOBAL_RELATIVE_ALT_INT,
                command=CMD_NAV_WAYPOINT,
                param2=float(wp.acceptance_radius_m),
                x=deg_to_e7(float(lat)),
                y=deg_to_e7(float(lon)),
                z=float(scenario.altitude_m),
            )
        )
    return Mission(tuple(items))
