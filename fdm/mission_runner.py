"""AUTO mode's mission execution: the cursor over the mission items and the active NAV item.

Inputs: the mission (``mission.items.MissionItem`` tuple, seq 0 = home), the parameter store
(WP_RADIUS, WP_LOITER_RAD, AIRSPEED_MIN/MAX), and at each call the aircraft's position and
altitude (local NED about the origin) and sim time. Outputs: the active :class:`Target` (and
the leg start ``prev_ne`` for waypoints) and callbacks to the owner: ``on_seq(seq)`` when the
current item changes (MISSION_CURRENT), ``on_reached(seq)`` when a NAV item completes
(MISSION_ITEM_REACHED), ``on_text(text)`` (STATUSTEXT), ``on_speed(m_s)`` (DO_CHANGE_SPEED).
State: items, current seq, active NAV item, loiter progress, DO_JUMP counters. Pure: no
clocks, no sockets; the owner (:class:`fdm.autopilot.Autopilot`) decides what "complete" means
for the mode (ArduPlane: RTL).

Items (ArduPlane semantics): NAV_WAYPOINT is reached within param2 (or WP_RADIUS when 0) or
on crossing the line through the waypoint perpendicular to the leg; LOITER_UNLIM /
RETURN_TO_LAUNCH / LAND (no landing is emulated: it circles the land point) never complete;
LOITER_TIME completes param1 seconds after reaching the circle, LOITER_TURNS after param1
turns on it, LOITER_TO_ALT on the circle within 5 m of its altitude; TAKEOFF (airborne)
completes at once. DO_JUMP (param1 target, param2 repeats, -1 forever) and DO_CHANGE_SPEED
(param2 airspeed) act; other DO items are skipped. Lat/lon 0 means "here"; relative altitude 0
means "keep the current altitude".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from fdm.navigation import waypoint_reached
from fdm.params import ParamStore
from mission.conventions import (
    CMD_DO_CHANGE_SPEED,
    CMD_DO_JUMP,
    CMD_NAV_LAND,
    CMD_NAV_LOITER_TIME,
    CMD_NAV_LOITER_TO_ALT,
    CMD_NAV_LOITER_TURNS,
    CMD_NAV_LOITER_UNLIM,
    CMD_NAV_RETURN_TO_LAUNCH,
    CMD_NAV_TAKEOFF,
    CMD_NAV_WAYPOINT,
    FRAME_ALTITUDE,
    AltitudeReference,
    altitude_above_origin_m,
)
from mission.frames import GeoOrigin, geodetic_to_ned
from mission.items import MissionItem

__all__ = ["Target", "MissionRunner", "NAV_COMMANDS"]

#: The NAV items this emulator flies (every other item is a DO item: acted on or skipped).
NAV_COMMANDS = frozenset(
    {
        CMD_NAV_WAYPOINT,
        CMD_NAV_LOITER_UNLIM,
        CMD_NAV_LOITER_TURNS,
        CMD_NAV_LOITER_TIME,
        CMD_NAV_RETURN_TO_LAUNCH,
        CMD_NAV_LAND,
        CMD_NAV_TAKEOFF,
        CMD_NAV_LOITER_TO_ALT,
    }
)
_LOITERS = (CMD_NAV_LOITER_UNLIM, CMD_NAV_LOITER_TIME, CMD_NAV_LOITER_TURNS, CMD_NAV_LOITER_TO_ALT)
_NEVER_DONE = (CMD_NAV_LOITER_UNLIM, CMD_NAV_RETURN_TO_LAUNCH, CMD_NAV_LAND)


@dataclass(frozen=True)
class Target:
    """A point to fly to and circle (local NED), altitude above the origin (up, m)."""

    north_m: float
    east_m: float
    altitude_m: float
    radius_m: float | None = None  # None: WP_LOITER_RAD
    clockwise: bool | None = None  # None: sign of WP_LOITER_RAD


def _noop(*_args) -> None:
    return None


class MissionRunner:
    """The mission cursor. ``home_altitude_m()`` gives home's altitude above the origin and
    ``rtl_target(altitude_now)`` the RTL point (both owned by the autopilot)."""

    def __init__(
        self,
        origin: GeoOrigin,
        params: ParamStore,
        *,
        home_altitude_m: Callable[[], float],
        rtl_target: Callable[[float], Target],
        items: tuple[MissionItem, ...] = (),
        on_seq: Callable[[int], None] = _noop,
        on_reached: Callable[[int], None] = _noop,
        on_text: Callable[[str], None] = _noop,
        on_speed: Callable[[float], None] = _noop,
    ) -> None:
        self.origin = origin
        self.params = params
        self._home_alt = home_altitude_m
        self._rtl_target = rtl_target
        self.items: tuple[MissionItem, ...] = tuple(items)
        self.seq = 0
        self.done = False
        self.nav_seq = -1
        self.target: Target | None = None
        self.prev_ne: tuple[float, float] | None = None
        self.on_seq, self.on_reached, self.on_text, self.on_speed = (
            on_seq,
            on_reached,
            on_text,
            on_speed,
        )
        self._jumps: dict[int, int] = {}
        self._loiter_started_s: float | None = None
        self._loiter_angle_rad = 0.0
        self._loiter_last_bearing: float | None = None

    def __len__(self) -> int:
        return len(self.items)

    @property
    def nav_item(self) -> MissionItem | None:
        return self.items[self.nav_seq] if 0 <= self.nav_seq < len(self.items) else None

    def _set_seq(self, seq: int) -> None:
        if seq != self.seq:
            self.seq = seq
            self.on_seq(seq)

    def load(self, items: tuple[MissionItem, ...]) -> None:
        """A new mission (seq 0 = home); keeps the cursor when still in range."""
        self.items = tuple(items)
        self._jumps.clear()
        if self.seq >= len(self.items):
            self._set_seq(0)

    def set_current(self, seq: int) -> bool:
        """Move the cursor (seq 0 becomes 1: home is not flown). False if out of range."""
        if not 0 <= seq < len(self.items):
            return False
        self._set_seq(max(seq, 1) if len(self.items) > 1 else seq)
        self.done = False
        return True

    def start(self, seq: int, here_ne: tuple[float, float], altitude_m: float) -> bool:
        """Run DO items from ``seq`` until a NAV item and make it active. False when the
        mission ran out (it is then ``done``)."""
        guard = 0
        while 0 < seq < len(self.items) and guard < 1000:
            guard += 1
            item = self.items[seq]
            self._set_seq(seq)
            if item.command in NAV_COMMANDS:
                self._activate(seq, item, here_ne, altitude_m)
                return True
            jump = self._do(seq, item)
            seq = jump if jump is not None else seq + 1
        self.done = True
        self.target = None
        return False

    def _do(self, seq: int, item: MissionItem) -> int | None:
        if item.command == CMD_DO_JUMP:
            target = int(item.param1) if math.isfinite(item.param1) else -1
            repeat = int(item.param2) if math.isfinite(item.param2) else 0
            count = self._jumps.get(seq, 0)
            if repeat < 0 or count < repeat:
                self._jumps[seq] = count + 1
                if 0 < target < len(self.items):
                    return target
            return None
        if item.command == CMD_DO_CHANGE_SPEED:
            if math.isfinite(item.param2) and item.param2 > 0:
                lo, hi = self.params.get("AIRSPEED_MIN"), self.params.get("AIRSPEED_MAX")
                self.on_speed(min(max(item.param2, lo), hi))
        return None

    def _item_target(self, item: MissionItem, here_ne, altitude_m: float) -> Target:
        if item.x == 0 and item.y == 0:
            north, east = here_ne
        else:
            n, e, _ = geodetic_to_ned(
                item.lat_deg, item.lon_deg, self.origin.alt_amsl_m, self.origin
            )
            north, east = float(n), float(e)
        reference = FRAME_ALTITUDE.get(item.frame)
        if reference is None or (reference is not AltitudeReference.AMSL and item.z == 0.0):
            return Target(north, east, altitude_m)  # no altitude given: keep the current one
        alt = altitude_above_origin_m(
            item.frame,
            item.z,
            origin_alt_amsl_m=self.origin.alt_amsl_m,
            home_above_origin_m=self._home_alt(),
        )
        return Target(north, east, alt)

    def _activate(self, seq: int, item: MissionItem, here_ne, altitude_m: float) -> None:
        prev = here_ne
        if self.target is not None and self.nav_seq != seq:
            # the next leg starts at the previous waypoint when it was reached near it
            # (within WP_RADIUS), else from wherever the aircraft is
            last = (self.target.north_m, self.target.east_m)
            if math.dist(here_ne, last) <= self.params.get("WP_RADIUS"):
                prev = last
        self.nav_seq = seq
        self.prev_ne = prev
        self._loiter_started_s = None
        self._loiter_angle_rad = 0.0
        self._loiter_last_bearing = None
        if item.command == CMD_NAV_RETURN_TO_LAUNCH:
            self.target = self._rtl_target(altitude_m)
        elif item.command == CMD_NAV_TAKEOFF:
            alt = self._home_alt() + item.z if item.z > 0 else altitude_m
            self.target = Target(here_ne[0], here_ne[1], max(alt, altitude_m))
        else:
            t = self._item_target(item, here_ne, altitude_m)
            radius, clockwise = None, None
            if item.command in _LOITERS:
                p = item.param2 if item.command == CMD_NAV_LOITER_TO_ALT else item.param3
                if math.isfinite(p) and p != 0:
                    radius, clockwise = abs(p), p > 0
            self.target = Target(t.north_m, t.east_m, t.altitude_m, radius, clockwise)

    def change_altitude(self, altitude_m: float) -> None:
        t = self.target
        if t is not None:
            self.target = Target(t.north_m, t.east_m, altitude_m, t.radius_m, t.clockwise)

    def step(self, state, loiter_radius_m: float) -> bool:
        """Check the active NAV item at ``state``; on completion report it and start the
        next one. False when the mission has run out."""
        if self.target is None or self.nav_item is None:
            return self.start(max(self.seq, 1), (state.north_m, state.east_m), -state.down_m)
        if not self._verify(state, loiter_radius_m):
            return True
        self.on_reached(self.nav_seq)
        return self.start(self.nav_seq + 1, (state.north_m, state.east_m), -state.down_m)

    def _verify(self, state, loiter_radius_m: float) -> bool:
        item, target = self.nav_item, self.target
        here = (state.north_m, state.east_m)
        dist = math.hypot(target.north_m - here[0], target.east_m - here[1])
        cmd = item.command
        if cmd == CMD_NAV_WAYPOINT:
            radius = item.param2 if math.isfinite(item.param2) and item.param2 > 0 else 0.0
            radius = radius or self.params.get("WP_RADIUS")
            if waypoint_reached(here, self.prev_ne, (target.north_m, target.east_m), radius):
                self.on_text(f"Reached waypoint #{self.nav_seq} dist {int(round(dist))}m")
                return True
            return False
        if cmd == CMD_NAV_TAKEOFF:
            return True
        if cmd in _NEVER_DONE:
            return False
        radius = target.radius_m or loiter_radius_m
        on_circle = dist <= radius * 1.1 + 5.0
        if cmd == CMD_NAV_LOITER_TIME:
            if self._loiter_started_s is None and on_circle:
                self._loiter_started_s = state.t_s
            hold = item.param1 if math.isfinite(item.param1) else 0.0
            started = self._loiter_started_s
            return started is not None and state.t_s - started >= hold
        if cmd == CMD_NAV_LOITER_TURNS:
            if on_circle:
                bearing = math.atan2(here[1] - target.east_m, here[0] - target.north_m)
                if self._loiter_last_bearing is not None:
                    turn = (bearing - self._loiter_last_bearing + math.pi) % (2 * math.pi)
                    self._loiter_angle_rad += abs(turn - math.pi)
                self._loiter_last_bearing = bearing
            turns = item.param1 if math.isfinite(item.param1) else 1.0
            return self._loiter_angle_rad >= 2 * math.pi * max(turns, 0.0)
        if cmd == CMD_NAV_LOITER_TO_ALT:
            return on_circle and abs(-state.down_m - target.altitude_m) < 5.0
        return True
