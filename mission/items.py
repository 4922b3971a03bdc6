"""Mission items as MAVLink carries them (MISSION_ITEM_INT), ArduPilot style.

A :class:`MissionItem` is the typed, validated twin of one MISSION_ITEM_INT: every module that
reads or writes missions (files, transfer, the SITL's mission server, the companion) speaks
in these, never in raw pymavlink messages. For global frames ``x``/``y`` are latitude and
longitude in degE7 (int) and ``z`` is altitude in metres (meaning given by ``frame``); for
local frames they are as MAVLink defines them.

ArduPilot keeps seq 0 as the home position; :class:`Mission` holds the plan items of one
``mission_type`` (mission, fence or rally) in seq order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mission.conventions import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY

__all__ = ["MissionItem", "Mission"]

# Old names of mission.conventions' MISSION_TYPE_*, kept while companion code is moved over.
MAV_MISSION_TYPE_MISSION = MISSION_TYPE_MISSION
MAV_MISSION_TYPE_FENCE = MISSION_TYPE_FENCE
MAV_MISSION_TYPE_RALLY = MISSION_TYPE_RALLY


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT. ``x``/``y`` are degE7 in global frames."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MISSION_TYPE_MISSION

    def __post_init__(self) -> None:
        if self.seq < 0 or self.seq > 0xFFFF:
            raise ValueError(f"MissionItem.seq must be in [0, 65535], got {self.seq}")
        if not 0 <= self.command <= 0xFFFF:
            raise ValueError(f"MissionItem.command must be in [0, 65535], got {self.command}")
        for name in ("x", "y"):
            value = getattr(self, name)
            if not isinstance(value, int) or not -(2**31) <= value < 2**31:
                raise ValueError(f"MissionItem.{name} must be an int32, got {value!r}")
        # params may be NaN (MAVLink's "unused/default"), but z must be a number
        if not math.isfinite(self.z):
            raise ValueError(f"MissionItem.z must be finite, got {self.z!r}")

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7


@dataclass(frozen=True)
class Mission:
    """The items of one mission type, seq 0..n-1 in order (seq 0 is home for missions)."""

    items: tuple[MissionItem, ...] = field(default_factory=tuple)
    mission_type: int = MISSION_TYPE_MISSION

    def __post_init__(self) -> None:
        for i, item in enumerate(self.items):
            if item.seq != i:
                raise ValueError(f"Mission.items[{i}].seq is {item.seq}, expected {i}")
            if item.mission_type != self.mission_type:
                raise ValueError(
                    f"Mission.items[{i}].mission_type is {item.mission_type}, "
                    f"expected {self.mission_type}"
                )

    def __len__(self) -> int:
        return len(self.items)
