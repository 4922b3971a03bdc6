"""Waypoints, global (WGS84) and local (NED about an origin), and their MAVLink item form.

Stateless frozen dataclasses. A waypoint has an optional yaw (degrees clockwise from north;
None = free) and an acceptance radius. Its MAVLink form is MAV_CMD_NAV_WAYPOINT (16) with
param2 = acceptance radius (m), param4 = yaw (deg, NaN = free; ArduPlane ignores it), in
MAV_FRAME_GLOBAL_RELATIVE_ALT (altitude above home) or MAV_FRAME_GLOBAL (AMSL).
Geofences and rally points are in :mod:`mission.geofence`; scenario waypoints
(:class:`mission.scenario.ScenarioWaypoint`) are local and horizontal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.conventions import (
    CMD_NAV_WAYPOINT,
    DEFAULT_ACCEPTANCE_RADIUS_M,
    FRAME_ALTITUDE,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    AltitudeReference,
)
from mission.frames import GeoOrigin, geodetic_to_ned, ned_to_geodetic
from mission.geofence import deg_to_e7
from mission.items import Mission, MissionItem

__all__ = ["GlobalWaypoint", "LocalWaypoint", "mission_waypoints", "DEFAULT_ACCEPTANCE_RADIUS_M"]

#: The frames a waypoint can be read from -> whether its altitude is above home (terrain
#: frames are not waypoints here).
_FRAMES = {
    frame: reference is AltitudeReference.HOME
    for frame, reference in FRAME_ALTITUDE.items()
    if reference is not AltitudeReference.TERRAIN
}


def _check(yaw_deg: float | None, radius_m: float, what: str) -> None:
    if yaw_deg is not None and not math.isfinite(yaw_deg):
        raise ValueError(f"{what}.yaw_deg must be finite or None, got {yaw_deg!r}")
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise ValueError(f"{what}.acceptance_radius_m must be > 0, got {radius_m!r}")


@dataclass(frozen=True)
class GlobalWaypoint:
    """lat/lon degrees, ``alt_m`` above home (``relative_alt``) or AMSL."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    yaw_deg: float | None = None
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M
    relative_alt: bool = True

    def __post_init__(self) -> None:
        if not (-90 <= self.lat_deg <= 90 and -180 <= self.lon_deg <= 180):
            raise ValueError(
                f"GlobalWaypoint: lat/lon out of range ({self.lat_deg}, {self.lon_deg})"
            )
        if not math.isfinite(self.alt_m):
            raise ValueError("GlobalWaypoint.alt_m must be finite")
        _check(self.yaw_deg, self.acceptance_radius_m, "GlobalWaypoint")

    def to_item(self, seq: int) -> MissionItem:
        """The NAV_WAYPOINT mission item (see module docstring)."""
        return MissionItem(
            seq=seq,
            frame=FRAME_GLOBAL_RELATIVE_ALT if self.relative_alt else FRAME_GLOBAL,
            command=CMD_NAV_WAYPOINT,
            param2=float(self.acceptance_radius_m),
            param4=math.nan if self.yaw_deg is None else float(self.yaw_deg),
            x=deg_to_e7(self.lat_deg),
            y=deg_to_e7(self.lon_deg),
            z=float(self.alt_m),
        )

    @classmethod
    def from_item(cls, item: MissionItem) -> GlobalWaypoint:
        """From a NAV_WAYPOINT item in a global frame (param2 <= 0 -> default radius)."""
        if item.command != CMD_NAV_WAYPOINT or item.frame not in _FRAMES:
            raise ValueError(
                f"mission item {item.seq}: not a NAV_WAYPOINT in a global frame "
                f"(command {item.command}, frame {item.frame})"
            )
        radius = item.param2 if math.isfinite(item.param2) and item.param2 > 0 else None
        return cls(
            item.x / 1e7,
            item.y / 1e7,
            float(item.z),
            None if not math.isfinite(item.param4) else float(item.param4),
            DEFAULT_ACCEPTANCE_RADIUS_M if radius is None else float(radius),
            _FRAMES[item.frame],
        )

    def to_local(self, origin: GeoOrigin, home_alt_amsl_m: float | None = None) -> LocalWaypoint:
        """In NED about ``origin``; a relative altitude is taken above ``home_alt_amsl_m``
        (default: the origin's altitude). ``alt_m`` of the result is above the origin."""
        base = origin.alt_amsl_m if home_alt_amsl_m is None else home_alt_amsl_m
        amsl = self.alt_m + base if self.relative_alt else self.alt_m
        n, e, d = geodetic_to_ned(self.lat_deg, self.lon_deg, amsl, origin)
        return LocalWaypoint(float(n), float(e), -float(d), self.yaw_deg, self.acceptance_radius_m)


@dataclass(frozen=True)
class LocalWaypoint:
    """NED about an origin: ``north_m``, ``east_m``, ``alt_m`` above the origin (up)."""

    north_m: float
    east_m: float
    alt_m: float
    yaw_deg: float | None = None
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M

    def __post_init__(self) -> None:
        for name in ("north_m", "east_m", "alt_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"LocalWaypoint.{name} must be finite")
        _check(self.yaw_deg, self.acceptance_radius_m, "LocalWaypoint")

    def to_global(self, origin: GeoOrigin, *, relative_alt: bool = True) -> GlobalWaypoint:
        """WGS84; a relative altitude is above the origin's altitude."""
        lat, lon, amsl = ned_to_geodetic(self.north_m, self.east_m, -self.alt_m, origin)
        alt = float(amsl) - origin.alt_amsl_m if relative_alt else float(amsl)
        return GlobalWaypoint(
            float(lat), float(lon), alt, self.yaw_deg, self.acceptance_radius_m, relative_alt
        )


def mission_waypoints(mission: Mission) -> list[GlobalWaypoint]:
    """The NAV_WAYPOINT items after the home (seq >= 1) in global frames, in order."""
    return [
        GlobalWaypoint.from_item(it)
        for it in mission.items[1:]
        if it.command == CMD_NAV_WAYPOINT and it.frame in _FRAMES
    ]
