"""The flight plan the companion flies: waypoints and no-fly zones in the local NED frame.

Inputs: a mission (:class:`mission.items.Mission`, as downloaded from the vehicle or read from
a ``.plan`` / ``.waypoints`` file) with its geofence items, or a scenario
(:class:`mission.scenario.Scenario`). Outputs: a :class:`FlightPlan` (frozen). Pure.

Home: ArduPilot's mission (and the mission files, which follow it) has home at seq 0, which is
not a target; PX4's mission has no home item — every item is the mission, and home comes from
HOME_POSITION only. ``plan_from_mission(..., home_item=False)`` reads a PX4 mission.

Mission items used: NAV_WAYPOINT (16) and the loiter items (NAV_LOITER_UNLIM 17, _TURNS 18,
_TIME 19) as waypoints at their positions; other items are skipped and counted. NAV_WAYPOINT
param2 is the acceptance radius (0 -> the default); its param4 (yaw) is ignored, as ArduPlane
ignores it, so yaws are free — only a scenario's waypoints carry yaws (:func:`with_yaws_from`).
Altitude frames: the global frames, with :func:`mission.conventions.altitude_amsl_m`'s rule
(GLOBAL / GLOBAL_INT AMSL; GLOBAL_RELATIVE_ALT(_INT) and the terrain frames, taken as relative,
above home). Geofence items of type exclusion —
NAV_FENCE_POLYGON_VERTEX_EXCLUSION (5002, param1 vertex count) and NAV_FENCE_CIRCLE_EXCLUSION
(5004, param1 radius) — become no-fly zones; inclusion fences are not no-fly zones (skipped).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from companion.state import Waypoint
from mission.conventions import (
    CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    CMD_NAV_WAYPOINT,
    DEFAULT_ACCEPTANCE_RADIUS_M,
    GLOBAL_FRAMES,
    WAYPOINT_COMMANDS,
    altitude_amsl_m,
)
from mission.frames import GeoOrigin, geodetic_to_ned
from mission.items import Mission
from mission.zones import CircleZone, PolygonZone

__all__ = [
    "FlightPlan",
    "plan_from_mission",
    "plan_from_scenario",
    "with_yaws_from",
]


@dataclass(frozen=True)
class FlightPlan:
    """What the companion flies: the waypoints and no-fly zones in the local NED frame about
    ``origin``, where they came from (``source``, for people) and how many mission items were
    not flyable waypoints (``skipped_items``)."""

    waypoints: tuple[Waypoint, ...]
    zones: tuple[CircleZone | PolygonZone, ...]
    origin: GeoOrigin
    source: str
    skipped_items: int = 0

    def __post_init__(self) -> None:
        if len(self.waypoints) < 1:
            raise ValueError(f"flight plan from {self.source} has no waypoints")


def plan_from_mission(
    mission: Mission,
    origin: GeoOrigin,
    home_alt_amsl_m: float,
    fence: Mission | None = None,
    source: str = "vehicle",
    *,
    home_item: bool = True,
) -> FlightPlan:
    """Waypoints and exclusion zones from MAVLink mission/fence items: the waypoints from seq 1
    when seq 0 is home (``home_item``: ArduPilot, the mission files), from seq 0 without (PX4)."""
    waypoints = []
    skipped = 0
    for item in mission.items[1:] if home_item else mission.items:
        if item.command not in WAYPOINT_COMMANDS or item.frame not in GLOBAL_FRAMES:
            skipped += 1
            continue
        n, e, _ = geodetic_to_ned(item.lat_deg, item.lon_deg, origin.alt_amsl_m, origin)
        yaw = None  # ArduPlane ignores NAV_WAYPOINT's yaw (param4): free
        radius = DEFAULT_ACCEPTANCE_RADIUS_M
        if item.command == CMD_NAV_WAYPOINT:
            if math.isfinite(item.param2) and item.param2 > 0:
                radius = float(item.param2)
        alt_m = altitude_amsl_m(item.frame, item.z, home_alt_amsl_m) - origin.alt_amsl_m
        waypoints.append(Waypoint(float(n), float(e), yaw, radius, alt_m))
    zones = _fence_zones(fence, origin) if fence is not None else ()
    return FlightPlan(tuple(waypoints), zones, origin, source, skipped)


def _fence_zones(fence: Mission, origin: GeoOrigin) -> tuple:
    """The exclusion zones of ``fence`` in item order (mission.geofence.mission_to_fence groups
    polygons before circles, which would reorder the planner's zones)."""
    zones = []
    items = fence.items
    i = 0
    while i < len(items):
        item = items[i]
        n, e, _ = geodetic_to_ned(item.lat_deg, item.lon_deg, origin.alt_amsl_m, origin)
        if item.command == CMD_NAV_FENCE_CIRCLE_EXCLUSION:
            zones.append(CircleZone(float(n), float(e), float(item.param1)))
            i += 1
        elif item.command == CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION:
            count = int(item.param1)
            if count < 3 or i + count > len(items):
                raise ValueError(f"fence item {item.seq}: polygon with bad vertex count {count}")
            vertices = []
            for v in items[i : i + count]:
                vn, ve, _ = geodetic_to_ned(v.lat_deg, v.lon_deg, origin.alt_amsl_m, origin)
                vertices.append((float(vn), float(ve)))
            zones.append(PolygonZone(tuple(vertices)))
            i += count
        else:
            i += 1  # inclusion fences, return point: not no-fly zones
    return tuple(zones)


def plan_from_scenario(scenario) -> FlightPlan:
    """Waypoints (at the scenario altitude) and no-fly zones of a scenario. ``mission[0]`` is
    the start (where the SITL begins, the vehicle's home), so the targets are mission[1:], as
    in the mission the SITL serves."""
    waypoints = tuple(
        Waypoint(
            float(w.north_m),
            float(w.east_m),
            None if w.yaw_deg is None else math.radians(w.yaw_deg),
            float(w.acceptance_radius_m),
            float(scenario.altitude_m),
        )
        for w in scenario.mission[1:]  # mission[0] is the start (the vehicle's home)
    )
    source = f"scenario {scenario.path or scenario.name}"
    return FlightPlan(waypoints, tuple(scenario.no_fly_zones), scenario.origin, source)


def with_yaws_from(plan: FlightPlan, scenario, tolerance_m: float = 5.0) -> FlightPlan:
    """``plan`` with each waypoint's yaw taken from the scenario waypoint at its position."""
    out = []
    for w in plan.waypoints:
        yaw = w.yaw_rad
        for sw in scenario.mission:
            if math.hypot(sw.north_m - w.north_m, sw.east_m - w.east_m) <= tolerance_m:
                if sw.yaw_deg is not None:
                    yaw = math.radians(sw.yaw_deg)
                break
        out.append(replace(w, yaw_rad=yaw))
    return FlightPlan(tuple(out), plan.zones, plan.origin, plan.source, plan.skipped_items)
