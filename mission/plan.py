"""The in-memory mission plan shared by the file formats, and their error type.

A :class:`MissionPlan` is what a ``.plan`` file holds and a ``.waypoints`` file holds part of:
the mission (ArduPilot style, seq 0 = home), the geofence and the rally points, plus the
``.plan`` metadata (cruise/hover speed, firmware and vehicle type). Stateless.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mission.geofence import Geofence, RallyPoint
from mission.items import Mission, MissionItem

__all__ = ["MissionPlan", "MissionFileError"]


class MissionFileError(ValueError):
    """A mission file that cannot be read or written. The message names the file, the line
    (``.waypoints``) or JSON path (``.plan``), and the reason; ``.path``, ``.where``,
    ``.reason`` hold the parts."""

    def __init__(self, path: str, where: str, reason: str) -> None:
        self.path = path
        self.where = where
        self.reason = reason
        super().__init__(f"{path}: {where}: {reason}" if where else f"{path}: {reason}")


@dataclass(frozen=True)
class MissionPlan:
    """``mission``: seq 0 is home; ``fence``; ``rally``; ``.plan`` metadata."""

    mission: Mission = field(default_factory=Mission)
    fence: Geofence = field(default_factory=Geofence)
    rally: tuple[RallyPoint, ...] = ()
    cruise_speed_m_s: float = 15.0
    hover_speed_m_s: float = 5.0
    firmware_type: int = 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
    vehicle_type: int = 1  # MAV_TYPE_FIXED_WING
    ground_station: str = "QGroundControl"

    @property
    def home(self) -> MissionItem | None:
        return self.mission.items[0] if self.mission.items else None
