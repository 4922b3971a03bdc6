"""Geofences and rally points in WGS84, and their MAVLink mission-item form (ArduPilot style).

Stateless frozen dataclasses plus converters to/from :class:`mission.items.Mission` of
``mission_type`` FENCE / RALLY, the form the mission protocol uploads:

- a polygon of n vertices -> n items MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION (5001) or
  _EXCLUSION (5002), frame MAV_FRAME_GLOBAL, param1 = n, x/y = lat/lon degE7;
- a circle -> one MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION (5003) / _EXCLUSION (5004), param1 =
  radius (m);
- the optional breach return point -> MAV_CMD_NAV_FENCE_RETURN_POINT (5000), z = altitude;
- a rally point -> MAV_CMD_NAV_RALLY_POINT (5100), frame MAV_FRAME_GLOBAL_RELATIVE_ALT.

Item order is polygons (in order), then circles, then the return point — the order
QGroundControl and MAVSDK's ``.plan`` importer use. Fence and rally items carry
``current = 0`` and ``autocontinue = 0``. Degrees convert to degE7 with ``round(deg * 1e7)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission import conventions as _c
from mission.items import Mission, MissionItem

__all__ = [
    "FencePolygon",
    "FenceCircle",
    "Geofence",
    "RallyPoint",
    "fence_to_mission",
    "mission_to_fence",
    "rally_to_mission",
    "mission_to_rally",
    "deg_to_e7",
]

# short local names of mission.conventions' fence and rally commands
CMD_RETURN = _c.CMD_NAV_FENCE_RETURN_POINT
CMD_POLY_INC = _c.CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
CMD_POLY_EXC = _c.CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CMD_CIRCLE_INC = _c.CMD_NAV_FENCE_CIRCLE_INCLUSION
CMD_CIRCLE_EXC = _c.CMD_NAV_FENCE_CIRCLE_EXCLUSION
CMD_RALLY = _c.CMD_NAV_RALLY_POINT


def deg_to_e7(deg: float) -> int:
    """Degrees -> degE7 int (round half away from zero, as C's ``std::round``)."""
    v = float(deg) * 1e7
    return int(math.floor(abs(v) + 0.5)) * (1 if v >= 0 else -1)


def _check_latlon(lat: float, lon: float, what: str) -> None:
    if not (math.isfinite(lat) and math.isfinite(lon)):
        raise ValueError(f"{what}: latitude/longitude must be finite")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ValueError(f"{what}: latitude/longitude out of range: ({lat}, {lon})")


@dataclass(frozen=True)
class FencePolygon:
    """vertices ((lat_deg, lon_deg), ...), at least 3, not closed; inclusion or exclusion."""

    vertices_deg: tuple[tuple[float, float], ...]
    inclusion: bool = True

    def __post_init__(self) -> None:
        if len(self.vertices_deg) < 3:
            raise ValueError(
                f"FencePolygon needs at least 3 vertices, got {len(self.vertices_deg)}"
            )
        for i, (lat, lon) in enumerate(self.vertices_deg):
            _check_latlon(lat, lon, f"FencePolygon.vertices_deg[{i}]")


@dataclass(frozen=True)
class FenceCircle:
    lat_deg: float
    lon_deg: float
    radius_m: float
    inclusion: bool = True

    def __post_init__(self) -> None:
        _check_latlon(self.lat_deg, self.lon_deg, "FenceCircle")
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise ValueError(f"FenceCircle.radius_m must be > 0, got {self.radius_m}")


@dataclass(frozen=True)
class Geofence:
    """Polygons and circles; ``breach_return`` (lat_deg, lon_deg, alt_m) or None."""

    polygons: tuple[FencePolygon, ...] = ()
    circles: tuple[FenceCircle, ...] = ()
    breach_return: tuple[float, float, float] | None = None

    def __bool__(self) -> bool:
        return bool(self.polygons or self.circles or self.breach_return)


@dataclass(frozen=True)
class RallyPoint:
    """A rally (safe) point; ``alt_m`` relative to home."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        _check_latlon(self.lat_deg, self.lon_deg, "RallyPoint")
        if not math.isfinite(self.alt_m):
            raise ValueError("RallyPoint.alt_m must be finite")


def fence_to_mission(fence: Geofence) -> Mission:
    """The fence as FENCE-type mission items (see module docstring for the mapping)."""
    items: list[MissionItem] = []

    def add(**kw) -> None:
        items.append(
            MissionItem(
                seq=len(items),
                current=0,
                autocontinue=0,
                mission_type=_c.MISSION_TYPE_FENCE,
                **kw,
            )
        )

    for poly in fence.polygons:
        cmd = CMD_POLY_INC if poly.inclusion else CMD_POLY_EXC
        for lat, lon in poly.vertices_deg:
            add(
                frame=_c.FRAME_GLOBAL,
                command=cmd,
                param1=float(len(poly.vertices_deg)),
                x=deg_to_e7(lat),
                y=deg_to_e7(lon),
            )
    for c in fence.circles:
        add(
            frame=_c.FRAME_GLOBAL,
            command=CMD_CIRCLE_INC if c.inclusion else CMD_CIRCLE_EXC,
            param1=float(c.radius_m),
            x=deg_to_e7(c.lat_deg),
            y=deg_to_e7(c.lon_deg),
        )
    if fence.breach_return is not None:
        lat, lon, alt = fence.breach_return
        add(
            frame=_c.FRAME_GLOBAL_RELATIVE_ALT,
            command=CMD_RETURN,
            x=deg_to_e7(lat),
            y=deg_to_e7(lon),
            z=float(alt),
        )
    return Mission(tuple(items), _c.MISSION_TYPE_FENCE)


def mission_to_fence(mission: Mission) -> Geofence:
    """Inverse of :func:`fence_to_mission`; ValueError on malformed polygon runs."""
    polys: list[FencePolygon] = []
    circles: list[FenceCircle] = []
    ret = None
    items = mission.items
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (CMD_POLY_INC, CMD_POLY_EXC):
            n = int(it.param1)
            run = items[i : i + n]
            if n < 3 or len(run) < n or any(r.command != it.command for r in run):
                raise ValueError(f"fence item {i}: polygon of {n} vertices is incomplete")
            polys.append(
                FencePolygon(tuple((r.x / 1e7, r.y / 1e7) for r in run), it.command == CMD_POLY_INC)
            )
            i += n
            continue
        if it.command in (CMD_CIRCLE_INC, CMD_CIRCLE_EXC):
            circles.append(
                FenceCircle(it.x / 1e7, it.y / 1e7, float(it.param1), it.command == CMD_CIRCLE_INC)
            )
        elif it.command == CMD_RETURN:
            ret = (it.x / 1e7, it.y / 1e7, float(it.z))
        else:
            raise ValueError(f"fence item {i}: command {it.command} is not a fence command")
        i += 1
    return Geofence(tuple(polys), tuple(circles), ret)


def rally_to_mission(points: tuple[RallyPoint, ...] | list[RallyPoint]) -> Mission:
    """Rally points as RALLY-type mission items."""
    return Mission(
        tuple(
            MissionItem(
                seq=i,
                frame=_c.FRAME_GLOBAL_RELATIVE_ALT,
                command=CMD_RALLY,
                current=0,
                autocontinue=0,
                x=deg_to_e7(p.lat_deg),
                y=deg_to_e7(p.lon_deg),
                z=float(p.alt_m),
                mission_type=_c.MISSION_TYPE_RALLY,
            )
            for i, p in enumerate(points)
        ),
        _c.MISSION_TYPE_RALLY,
    )


def mission_to_rally(mission: Mission) -> tuple[RallyPoint, ...]:
    """Inverse of :func:`rally_to_mission`."""
    out = []
    for i, it in enumerate(mission.items):
        if it.command != CMD_RALLY:
            raise ValueError(f"rally item {i}: command {it.command} is not NAV_RALLY_POINT")
        out.append(RallyPoint(it.x / 1e7, it.y / 1e7, float(it.z)))
    return tuple(out)
