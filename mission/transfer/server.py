"""Vehicle-side mission protocol: a MissionServer holding one Mission per mission type.

Embedding (this is the whole API an autopilot emulator needs)::

    server = MissionServer(system_id=1, component_id=1, on_change=callback)
    server.load(mission)                     # optional: a mission known at start-up
    for msg in received_messages:            # decoded pymavlink v20 messages, any type
        send_all(server.handle(msg, now_s))  # replies, already addressed to the requester
    send_all(server.tick(now_s))             # every loop (>= 10 Hz): request retries, timeouts
    server.mission(MAV_MISSION_TYPE_MISSION) # the accepted items (seq 0 = home)
    server.current_seq / server.set_current(seq) / server.mission_current_message()

Inputs: decoded messages (MISSION_COUNT, MISSION_ITEM_INT / MISSION_ITEM, MISSION_REQUEST_LIST,
MISSION_REQUEST_INT / MISSION_REQUEST, MISSION_CLEAR_ALL, MISSION_SET_CURRENT, MISSION_ACK;
others are ignored) and ``now_s`` (any monotonic seconds, e.g. sim time). Outputs: messages to
send. State: per mission type the stored Mission and at most one upload in progress; the
current mission seq. Callbacks: ``on_change(mission_type, mission)`` after an accepted upload
or a clear; ``on_current(seq)`` after MISSION_SET_CURRENT changed the current item.

Behaviour (ArduPilot's GCS_MAVLink MissionItemProtocol is the model; differences noted):

- Upload: MISSION_COUNT(n) -> we request seq 0..n-1 in order with MISSION_REQUEST_INT, re-sending
  the request every ``item_retry_s`` (0.25 s; ArduPilot: 1 s + stream slow-down) until the
  item arrives; after ``upload_timeout_s`` (8 s, as ArduPilot) without a new item the upload
  is abandoned with MISSION_ACK MAV_MISSION_OPERATION_CANCELLED. Each item is validated;
  the first bad one ends the upload with its MAV_MISSION_* result. The stored mission is
  replaced only when every item has arrived (ArduPilot overwrites in place as items come).
- Errors: n > capacity -> MAV_MISSION_NO_SPACE; an item ahead of the expected seq ->
  MAV_MISSION_INVALID_SEQUENCE (not final, the request is repeated); frame not supported for the
  type -> MAV_MISSION_UNSUPPORTED_FRAME; a command that does not belong in a fence / rally list
  -> MAV_MISSION_UNSUPPORTED; NaN or infinite param1-3, infinite param4, a latitude or
  longitude out of range, NaN z -> MAV_MISSION_INVALID_PARAM1..7 (NaN param4 is allowed: MAVLink's
  "yaw unchanged"); a COUNT, request or clear while another peer uploads that type ->
  MAV_MISSION_DENIED; a GCS's MISSION_ACK during its upload cancels the upload.
- A repeated COUNT from the uploading peer restarts the upload (as ArduPilot) unless it is a
  copy of the starting one arriving before item 0; a repeated final item after completion is
  answered with the ACK again (the GCS lost it).
- Download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST_INT(seq) -> MISSION_ITEM_INT
  (legacy MISSION_REQUEST -> MISSION_ITEM); a seq beyond the list -> MAV_MISSION_INVALID_SEQUENCE.
- Home: ArduPilot keeps home at seq 0 of the mission. An uploaded seq 0 is stored as sent;
  :meth:`set_home` overwrites seq 0 (as ArduPilot does when it sets home) and is kept across a
  clear, so a cleared mission downloads as the single home item once home is known.
- MISSION_ITEM(_INT) with ``current`` = 2 or 3 is ArduPilot's guided goto / altitude change,
  not the mission protocol: ignored here (returns no replies); the owner handles it.
- MISSION_SET_CURRENT(seq) with seq < len -> current = seq; answered with MISSION_CURRENT either
  way (unchanged on a bad seq). A newly accepted mission starts at seq 1 (the first item after
  home), or 0 if it has a single item.
- PX4's convention (``home_at_seq0=False``, :mod:`fdm.px4`): there is no home item — seq 0 is
  the first mission item, a newly accepted mission starts at seq 0, MISSION_CURRENT's total
  counts every item, and home is only ever reported by HOME_POSITION (:meth:`set_home` is
  refused).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.codec import item_to_legacy_message, item_to_message, message_to_item
from mission.conventions import (
    CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    CMD_NAV_FENCE_CIRCLE_INCLUSION,
    CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    CMD_NAV_FENCE_RETURN_POINT,
    CMD_NAV_RALLY_POINT,
    GLOBAL_FRAMES,
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
)
from mission.items import Mission, MissionItem

__all__ = ["MissionServer", "ServerTimeouts", "DEFAULT_CAPACITY", "validate_item_message"]

Message = object

MISSION = MISSION_TYPE_MISSION
FENCE = MISSION_TYPE_FENCE
RALLY = MISSION_TYPE_RALLY
TYPES = (MISSION, FENCE, RALLY)

#: Default item capacity per mission type (items, home included).
DEFAULT_CAPACITY: dict[int, int] = {MISSION: 700, FENCE: 100, RALLY: 100}

SUPPORTED_FRAMES: dict[int, frozenset[int]] = {
    MISSION: GLOBAL_FRAMES | {mavlink.MAV_FRAME_MISSION},
    FENCE: GLOBAL_FRAMES,
    RALLY: GLOBAL_FRAMES,
}
FENCE_COMMANDS = frozenset(
    {
        CMD_NAV_FENCE_RETURN_POINT,
        CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        CMD_NAV_FENCE_CIRCLE_INCLUSION,
        CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    }
)
RALLY_COMMANDS = frozenset({CMD_NAV_RALLY_POINT})

_PARAM_RESULTS = (
    mavlink.MAV_MISSION_INVALID_PARAM1,
    mavlink.MAV_MISSION_INVALID_PARAM2,
    mavlink.MAV_MISSION_INVALID_PARAM3,
    mavlink.MAV_MISSION_INVALID_PARAM4,
)


@dataclass(frozen=True)
class ServerTimeouts:
    """Vehicle-side timing in seconds (see the module docstring)."""

    item_retry_s: float = 0.25
    upload_timeout_s: float = 8.0

    def __post_init__(self) -> None:
        if not 0 < self.item_retry_s < self.upload_timeout_s:
            raise ValueError(
                "ServerTimeouts needs 0 < item_retry_s < upload_timeout_s, got "
                f"{self.item_retry_s}, {self.upload_timeout_s}"
            )


def validate_item_message(
    msg: Message, mission_type: int, frames: dict[int, frozenset[int]] | None = None
) -> int:
    """MAV_MISSION_ACCEPTED or the MAV_MISSION_* error for one MISSION_ITEM(_INT)."""
    frames = frames or SUPPORTED_FRAMES
    if msg.frame not in frames.get(mission_type, frozenset()):
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    if mission_type == FENCE and msg.command not in FENCE_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if mission_type == RALLY and msg.command not in RALLY_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED
    params = (msg.param1, msg.param2, msg.param3, msg.param4)
    for i, value in enumerate(params):
        if math.isinf(value) or (math.isnan(value) and i < 3):
            return _PARAM_RESULTS[i]
    if msg.frame in GLOBAL_FRAMES:
        scale = 1.0 if msg.get_type() == "MISSION_ITEM_INT" else 1e7
        x, y = msg.x * scale, msg.y * scale
        if not (math.isfinite(x) and abs(x) <= 90e7):
            return mavlink.MAV_MISSION_INVALID_PARAM5_X
        if not (math.isfinite(y) and abs(y) <= 180e7):
            return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    elif not (math.isfinite(msg.x) and math.isfinite(msg.y)):
        return mavlink.MAV_MISSION_INVALID_PARAM5_X
    if not math.isfinite(msg.z):
        return mavlink.MAV_MISSION_INVALID_PARAM7
    return mavlink.MAV_MISSION_ACCEPTED


@dataclass
class _Upload:
    peer: tuple[int, int]
    count: int
    started_s: float
    last_item_s: float
    last_request_s: float
    items: list[MissionItem] = field(default_factory=list)


class MissionServer:
    """Holds the vehicle's mission, fence and rally lists and serves the mission protocol."""

    def __init__(
        self,
        system_id: int = 1,
        component_id: int = 1,
        *,
        capacity: dict[int, int] | None = None,
        timeouts: ServerTimeouts | None = None,
        supported_frames: dict[int, frozenset[int]] | None = None,
        on_change: Callable[[int, Mission], None] | None = None,
        on_current: Callable[[int], None] | None = None,
        home_at_seq0: bool = True,
    ) -> None:
        self.home_at_seq0 = bool(home_at_seq0)
        self.system_id = int(system_id)
        self.component_id = int(component_id)
        self.capacity = {**DEFAULT_CAPACITY, **(capacity or {})}
        self.timeouts = timeouts or ServerTimeouts()
        self.supported_frames = supported_frames or SUPPORTED_FRAMES
        self.on_change = on_change
        self.on_current = on_current
        self._missions: dict[int, Mission] = {t: Mission((), t) for t in TYPES}
        self._uploads: dict[int, _Upload] = {}
        self._completed: dict[int, tuple[tuple[int, int], int]] = {}
        self._home: MissionItem | None = None
        self.current_seq = 0
        self.stats = {"ignored": 0, "request_retries": 0, "duplicates": 0, "cancelled": 0}

    # -- owner API ------------------------------------------------------------------------
    def mission(self, mission_type: int = MISSION) -> Mission:
        return self._missions[mission_type]

    def busy(self, mission_type: int = MISSION) -> bool:
        """True while an upload of that type is in progress."""
        return mission_type in self._uploads

    def load(self, mission: Mission) -> None:
        """Replace a list directly (start-up); no callback."""
        if mission.mission_type not in TYPES:
            raise ValueError(f"MissionServer.load: unknown mission_type {mission.mission_type}")
        self._missions[mission.mission_type] = mission
        if mission.mission_type == MISSION:
            first = 1 if self.home_at_seq0 else 0
            self.current_seq = min(first, max(len(mission) - 1, 0))

    def set_home(self, home: MissionItem) -> None:
        """Make ``home`` (seq 0, mission type) item 0 of the mission, now and after clears."""
        if not self.home_at_seq0:
            raise ValueError("MissionServer.set_home: this mission convention has no home item")
        if home.seq != 0 or home.mission_type != MISSION:
            raise ValueError("MissionServer.set_home: home must be seq 0 of the mission type")
        self._home = home
        items = self._missions[MISSION].items
        self._missions[MISSION] = Mission((home, *items[1:]), MISSION)

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < len(self._missions[MISSION]):
            return False
        changed = seq != self.current_seq
        self.current_seq = seq
        if changed and self.on_current is not None:
            self.on_current(seq)
        return True

    def mission_current_message(self) -> Message:
        """MISSION_CURRENT (``total`` excludes home, MAVLink: UINT16_MAX with no mission)."""
        n = len(self._missions[MISSION])
        if not self.home_at_seq0:
            total = n
        else:
            total = n - 1 if n > 0 else 0xFFFF
        return mavlink.MAVLink_mission_current_message(self.current_seq, total)

    # -- protocol -------------------------------------------------------------------------
    def handle(self, msg: Message, now_s: float) -> list[Message]:
        """React to one decoded message; return the replies (addressed to its sender)."""
        kind = msg.get_type()
        handler = self._HANDLERS.get(kind)
        if handler is None:
            return []
        if getattr(msg, "target_system", 0) not in (0, self.system_id) or getattr(
            msg, "target_component", 0
        ) not in (0, self.component_id):
            self.stats["ignored"] += 1
            return []
        return handler(self, msg, (msg.get_srcSystem(), msg.get_srcComponent()), now_s)

    def tick(self, now_s: float) -> list[Message]:
        """Re-send pending item requests; abandon uploads that went silent."""
        out: list[Message] = []
        for mtype, up in list(self._uploads.items()):
            if now_s - up.last_item_s > self.timeouts.upload_timeout_s:
                del self._uploads[mtype]
                self.stats["cancelled"] += 1
                out.append(self._ack(up.peer, mavlink.MAV_MISSION_OPERATION_CANCELLED, mtype))
            elif now_s - up.last_request_s >= self.timeouts.item_retry_s:
                self.stats["request_retries"] += 1
                out.append(self._request(up, mtype, now_s))
        return out

    # -- helpers --------------------------------------------------------------------------
    @staticmethod
    def _ack(peer: tuple[int, int], result: int, mission_type: int) -> Message:
        return mavlink.MAVLink_mission_ack_message(peer[0], peer[1], result, mission_type)

    @staticmethod
    def _request(up: _Upload, mission_type: int, now_s: float) -> Message:
        up.last_request_s = now_s
        return mavlink.MAVLink_mission_request_int_message(
            up.peer[0], up.peer[1], len(up.items), mission_type
        )

    def _busy_for(self, mission_type: int, peer: tuple[int, int]) -> bool:
        up = self._uploads.get(mission_type)
        return up is not None and up.peer != peer

    def _commit(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        if mission_type == MISSION and not items and self._home is not None:
            items = (self._home,)
        mission = Mission(items, mission_type)
        self.load(mission)
        if self.on_change is not None:
            self.on_change(mission_type, mission)

    # -- handlers (msg, peer, now) -> replies ---------------------------------------------
    def _on_count(self, msg: Message, peer: tuple[int, int], now_s: float) -> list[Message]:
        mtype, count = int(msg.mission_type), int(msg.count)
        if mtype not in TYPES:
            return [self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if self._busy_for(mtype, peer):
            return [self._ack(peer, mavlink.MAV_MISSION_DENIED, mtype)]
        if count > self.capacity[mtype]:
            return [self._ack(peer, mavlink.MAV_MISSION_NO_SPACE, mtype)]
        up = self._uploads.get(mtype)
        if up is not None and up.count == count and not up.items:
            self.stats["duplicates"] += 1
            return [self._request(up, mtype, now_s)]
        self._completed.pop(mtype, None)
        if count == 0:
            self._uploads.pop(mtype, None)
            self._commit(mtype, ())
            return [self._ack(peer, mavlink.MAV_MISSION_ACCEPTED, mtype)]
        up = _Upload(peer, count, now_s, now_s, now_s)
        self._uploads[mtype] = up
        return [self._request(up, mtype, now_s)]

    def _on_item(self, msg: Message, peer: tuple[int, int], now_s: float) -> list[Message]:
        mtype, seq = int(msg.mission_type), int(msg.seq)
        if int(msg.current) in (2, 3):
            self.stats["ignored"] += 1  # a guided goto / altitude change: the owner's business
            return []
        up = self._uploads.get(mtype)
        if up is None:
            done = self._completed.get(mtype)
            if done is not None and done == (peer, seq + 1):
                self.stats["duplicates"] += 1  # the GCS lost our final ack
                return [self._ack(peer, mavlink.MAV_MISSION_ACCEPTED, mtype)]
            self.stats["ignored"] += 1
            return []
        if up.peer != peer:
            return [self._ack(peer, mavlink.MAV_MISSION_DENIED, mtype)]
        expected = len(up.items)
        if seq < expected:
            self.stats["duplicates"] += 1
            return [self._request(up, mtype, now_s)]
        if seq > expected:
            return [
                self._ack(peer, mavlink.MAV_MISSION_INVALID_SEQUENCE, mtype),
                self._request(up, mtype, now_s),
            ]
        result = validate_item_message(msg, mtype, self.supported_frames)
        if result == mavlink.MAV_MISSION_ACCEPTED:
            try:
                item = message_to_item(msg)
            except ValueError:
                result = mavlink.MAV_MISSION_INVALID
        if result != mavlink.MAV_MISSION_ACCEPTED:
            del self._uploads[mtype]
            return [self._ack(peer, result, mtype)]
        up.items.append(item)
        up.last_item_s = now_s
        if len(up.items) < up.count:
            return [self._request(up, mtype, now_s)]
        del self._uploads[mtype]
        self._completed[mtype] = (peer, up.count)
        self._commit(mtype, tuple(up.items))
        return [self._ack(peer, mavlink.MAV_MISSION_ACCEPTED, mtype)]

    def _on_request_list(self, msg: Message, peer: tuple[int, int], now_s: float) -> list:
        mtype = int(msg.mission_type)
        if mtype not in TYPES:
            return [self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if mtype in self._uploads:
            return [self._ack(peer, mavlink.MAV_MISSION_DENIED, mtype)]
        count = len(self._missions[mtype])
        return [mavlink.MAVLink_mission_count_message(peer[0], peer[1], count, mtype)]

    def _on_request(self, msg: Message, peer: tuple[int, int], now_s: float) -> list:
        mtype, seq = int(msg.mission_type), int(msg.seq)
        if mtype not in TYPES:
            return [self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if mtype in self._uploads:
            return [self._ack(peer, mavlink.MAV_MISSION_DENIED, mtype)]
        items = self._missions[mtype].items
        if seq >= len(items):
            return [self._ack(peer, mavlink.MAV_MISSION_INVALID_SEQUENCE, mtype)]
        item = items[seq]
        if mtype == MISSION:
            item = _with_current(item, int(seq == self.current_seq))
        if msg.get_type() == "MISSION_REQUEST":
            return [item_to_legacy_message(item, peer[0], peer[1])]
        return [item_to_message(item, peer[0], peer[1])]

    def _on_clear(self, msg: Message, peer: tuple[int, int], now_s: float) -> list:
        mtype = int(msg.mission_type)
        types = TYPES if mtype == mavlink.MAV_MISSION_TYPE_ALL else (mtype,)
        if any(t not in TYPES for t in types):
            return [self._ack(peer, mavlink.MAV_MISSION_UNSUPPORTED, mtype)]
        if any(t in self._uploads for t in types):
            return [self._ack(peer, mavlink.MAV_MISSION_DENIED, mtype)]
        for t in types:
            self._completed.pop(t, None)
            self._commit(t, ())
        return [self._ack(peer, mavlink.MAV_MISSION_ACCEPTED, mtype)]

    def _on_set_current(self, msg: Message, peer: tuple[int, int], now_s: float) -> list:
        self.set_current(int(msg.seq))
        return [self.mission_current_message()]

    def _on_ack(self, msg: Message, peer: tuple[int, int], now_s: float) -> list:
        mtype = int(msg.mission_type)
        up = self._uploads.get(mtype)
        if up is not None and up.peer == peer:
            del self._uploads[mtype]  # the uploading GCS gave up
            self.stats["cancelled"] += 1
        return []

    _HANDLERS = {
        "MISSION_COUNT": _on_count,
        "MISSION_ITEM_INT": _on_item,
        "MISSION_ITEM": _on_item,
        "MISSION_REQUEST_LIST": _on_request_list,
        "MISSION_REQUEST_INT": _on_request,
        "MISSION_REQUEST": _on_request,
        "MISSION_CLEAR_ALL": _on_clear,
        "MISSION_SET_CURRENT": _on_set_current,
        "MISSION_ACK": _on_ack,
    }


def _with_current(item: MissionItem, current: int) -> MissionItem:
    return item if item.current == current else replace(item, current=current)
