"""MissionItem <-> MISSION_ITEM_INT / MISSION_ITEM message conversion (one encode, one decode).

Inputs: :class:`mission.items.MissionItem` or a decoded pymavlink v20 ``MISSION_ITEM_INT`` /
``MISSION_ITEM`` message. Outputs: the other one. No state, no I/O.

MISSION_ITEM_INT carries ``x``/``y`` as int32 (degE7 in global frames) and is what every
current autopilot and GCS uses; the legacy float MISSION_ITEM carries degrees as float32 in
global frames. For the legacy message the degE7 <-> degrees step happens here and only here.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.conventions import GLOBAL_FRAMES
from mission.items import MissionItem

__all__ = [
    "item_to_message",
    "item_to_legacy_message",
    "message_to_item",
]


def _fields(item: MissionItem, target_system: int, target_component: int, x, y) -> tuple:
    """The MISSION_ITEM(_INT) constructor arguments, in field order, with ``x``/``y`` given."""
    return (
        target_system,
        target_component,
        item.seq,
        item.frame,
        item.command,
        item.current,
        item.autocontinue,
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        x,
        y,
        item.z,
        item.mission_type,
    )


def item_to_message(
    item: MissionItem, target_system: int, target_component: int
) -> mavlink.MAVLink_mission_item_int_message:
    """One MISSION_ITEM_INT addressed to ``target_system``/``target_component``."""
    return mavlink.MAVLink_mission_item_int_message(
        *_fields(item, target_system, target_component, item.x, item.y)
    )


def item_to_legacy_message(
    item: MissionItem, target_system: int, target_component: int
) -> mavlink.MAVLink_mission_item_message:
    """The deprecated float MISSION_ITEM (answer to a MISSION_REQUEST); degrees in global frames."""
    scale = 1e-7 if item.frame in GLOBAL_FRAMES else 1.0
    return mavlink.MAVLink_mission_item_message(
        *_fields(item, target_system, target_component, item.x * scale, item.y * scale)
    )


def message_to_item(msg: object) -> MissionItem:
    """A decoded MISSION_ITEM_INT or MISSION_ITEM -> MissionItem.

    Raises ``ValueError`` naming the message and field when a value cannot be represented
    (e.g. a NaN latitude in a legacy MISSION_ITEM, or a NaN ``z``).
    """
    kind = msg.get_type()
    if kind == "MISSION_ITEM_INT":
        x, y = int(msg.x), int(msg.y)
    elif kind == "MISSION_ITEM":
        scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1.0
        coords = []
        for name in ("x", "y"):
            value = float(getattr(msg, name)) * scale
            if not math.isfinite(value):
                raise ValueError(f"MISSION_ITEM seq {msg.seq}: {name} is {value!r}")
            coords.append(int(round(value)))
        x, y = coords
    else:
        raise ValueError(f"expected MISSION_ITEM_INT or MISSION_ITEM, got {kind}")
    try:
        return MissionItem(
            seq=int(msg.seq),
            frame=int(msg.frame),
            command=int(msg.command),
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=x,
            y=y,
            z=float(msg.z),
            mission_type=int(getattr(msg, "mission_type", 0)),
        )
    except ValueError as exc:
        raise ValueError(f"{kind} seq {msg.seq}: {exc}") from exc
