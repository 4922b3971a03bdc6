"""ArduPlane-like mode logic: modes, arming, home, mission execution, guided targets, failsafe.

Inputs: the aircraft state (``fdm.aircraft.AircraftState``; SI, NED about the scenario origin)
at the navigation rate (the sim calls :meth:`Autopilot.update` at 20 Hz), mode/arming/guided
requests from :mod:`fdm.commands`, the mission (``mission.items.MissionItem`` tuples, seq 0 =
home) from the mission server, and GCS heartbeats. Outputs: a
:data:`fdm.navigation.NavDemand` per update (what the navigation law must fly: a leg, a loiter
circle, a course, a fixed bank, or sticks centred, plus altitude and airspeed targets) and a
queue of :class:`Event` (STATUSTEXT, MISSION_CURRENT, MISSION_ITEM_REACHED, mode changes)
drained by the sim. State: mode, armed, home, the mission cursor (a
:class:`fdm.mission_runner.MissionRunner`, ``.mission``), the guided target (one
:class:`GuidedTarget`, replaced as a whole), the bank override, the mode target, the speed
override, failsafe timers.

Pure: time is the state's ``t_s`` (sim time) or an explicit ``now_s``; no sockets, no clocks,
no JSBSim. Mode numbers are ArduPlane's custom_mode (see :data:`fdm.telemetry.MODE_NUMBERS`).

Behaviour (ArduPlane 4.x where it applies, checked against ArduPlane's sources):

- AUTO starts at the current mission item (seq 0, home, is skipped) and flies the mission as
  :mod:`fdm.mission_runner` describes (waypoints, loiters, DO_JUMP, DO_CHANGE_SPEED); each
  finished item sends MISSION_ITEM_REACHED; the end of the mission switches to RTL with
  "Mission complete, changing mode to RTL". AUTO without a mission is refused.
- GUIDED flies to the guided point and loiters there at WP_LOITER_RAD indefinitely; entering
  GUIDED without a point loiters where it is. A heading target (GUIDED_CHANGE_HEADING) has no
  timeout; a new guided point cancels it. A bank from SET_ATTITUDE_TARGET overrides both for
  3 s (pitch and thrust of that message are not emulated).
- LOITER circles its entry position; RTL flies home and circles it at RTL_ALTITUDE; CIRCLE holds
  a bank of ROLL_LIMIT_DEG / 3 at the entry altitude; FBWA holds wings level and the entry
  altitude (no RC is emulated); MANUAL centres the sticks (surfaces neutral, trim throttle);
  TAKEOFF (airborne) climbs to at least 30 m above home and circles.
- Disarmed: throttle is cut (the sim applies it); disarming in flight needs the force code.
- Failsafe: with FS_GCS_ENABL=1, no heartbeat from SYSID_MYGCS for FS_LONG_TIMEOUT seconds
  (after one was seen) switches to RTL once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fdm.mission_runner import MissionRunner, Target
from fdm.navigation import Bank, Course, Leg, Loiter, Manual, NavDemand
from fdm.params import ParamStore
from fdm.telemetry import MODE_NAMES, MODE_NUMBERS
from mission.conventions import CMD_NAV_WAYPOINT
from mission.frames import GeoOrigin, ned_to_geodetic
from mission.items import MissionItem

__all__ = ["Home", "Event", "Autopilot", "GuidedTarget", "Slew", "FLIGHT_MODES"]

MANUAL, CIRCLE, FBWA, AUTO, RTL, LOITER, TAKEOFF, GUIDED = (
    MODE_NUMBERS[n]
    for n in ("MANUAL", "CIRCLE", "FBWA", "AUTO", "RTL", "LOITER", "TAKEOFF", "GUIDED")
)
#: custom_mode numbers this emulator accepts.
FLIGHT_MODES = frozenset(MODE_NUMBERS.values())

_C = mavlink
_FORCE_DISARM_MAGIC = 21196.0
_TAKEOFF_MIN_ALT_M = 30.0


@dataclass(frozen=True)
class Home:
    """Home: geodetic and local NED (about the scenario origin)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    north_m: float
    east_m: float
    down_m: float


@dataclass(frozen=True)
class Event:
    """Something the sim must tell the world: kind "statustext" (severity, text),
    "mission_current" (seq), "item_reached" (seq), "mode_change" (mode name),
    "offboard_loss" (PX4: ``ref_s`` the vehicle time of the last setpoint received)."""

    kind: str
    t_s: float
    seq: int = 0
    severity: int = _C.MAV_SEVERITY_INFO
    text: str = ""
    ref_s: float | None = None


@dataclass(frozen=True)
class Slew:
    """A demand moving to ``goal`` at ``rate`` units per second of sim time (0: at once).
    ``t_s``: the sim time it was last stepped (None: not yet; the first step moves nothing)."""

    value: float
    goal: float
    rate: float = 0.0
    t_s: float | None = None

    def step(self, t_s: float) -> Slew:
        dt = 0.0 if self.t_s is None else max(t_s - self.t_s, 0.0)
        step = self.rate * dt
        value = self.value + max(-step, min(step, self.goal - self.value))
        return Slew(value, self.goal, self.rate, t_s)


@dataclass(frozen=True)
class Heading:
    """GUIDED_CHANGE_HEADING: a course over ground (radians) flown with a bank limit."""

    course_rad: float
    max_roll_rad: float = math.inf


@dataclass(frozen=True)
class GuidedTarget:
    """What GUIDED flies, one value replaced as a whole at each request and each step.

    ``point``: the point flown to and circled; its ``altitude_m`` is the altitude demand.
    ``heading``: a course demand that replaces the point's circle (None: circle the point).
    ``altitude``: an altitude slew under way (GUIDED_CHANGE_ALTITUDE with a rate), moving
    ``point.altitude_m``; None when there is none. ``airspeed``: the airspeed demand and its
    slew (None: the cruise airspeed). ``step_t_s``: the sim time of the last GUIDED step
    (a new altitude slew counts from it)."""

    point: Target
    heading: Heading | None = None
    altitude: Slew | None = None
    airspeed: Slew | None = None
    step_t_s: float | None = None

    def stepped(self, t_s: float) -> GuidedTarget:
        """The target at sim time ``t_s``: slews advanced."""
        airspeed = None if self.airspeed is None else self.airspeed.step(t_s)
        point, altitude = self.point, self.altitude
        if altitude is not None:
            altitude = altitude.step(t_s)
            point = replace(point, altitude_m=altitude.value)
            if altitude.value == altitude.goal:
                altitude = None
        return GuidedTarget(point, self.heading, altitude, airspeed, t_s)


@dataclass(frozen=True)
class BankOverride:
    """SET_ATTITUDE_TARGET in GUIDED: hold ``roll_rad`` until sim time ``until_s``."""

    roll_rad: float
    until_s: float


class Autopilot:
    """The mode logic. ``origin`` is the scenario's local frame origin; ``home_ne`` the home
    position (on the ground at origin altitude); ``params`` the live parameter store."""

    def __init__(
        self,
        origin: GeoOrigin,
        params: ParamStore,
        *,
        home_ne: tuple[float, float] = (0.0, 0.0),
        mode: int = AUTO,
        armed: bool = True,
        mission: tuple[MissionItem, ...] = (),
    ) -> None:
        self.origin = origin
        self.params = params
        lat, lon, alt = ned_to_geodetic(home_ne[0], home_ne[1], 0.0, origin)
        self.home: Home | None = Home(
            float(lat), float(lon), float(alt), float(home_ne[0]), float(home_ne[1]), 0.0
        )
        self.armed = bool(armed)
        self.mode = MANUAL
        self.failsafe = False
        self._events: list[Event] = []
        self._t_s = 0.0
        self._state = None
        self.mission = MissionRunner(
            origin,
            params,
            home_altitude_m=self.home_altitude_m,
            rtl_target=self._rtl_target,
            items=tuple(mission),
            on_seq=self._on_seq,
            on_reached=self._on_reached,
            on_text=self._text,
            on_speed=self.set_speed_override,
        )
        # guided and mode targets
        self._guided: GuidedTarget | None = None  # set on entering GUIDED
        self._bank_override: BankOverride | None = None
        self._mode_target: Target | None = None
        self._hold_altitude_m = 0.0
        self._speed_override_m_s: float | None = None
        # failsafe
        self._last_gcs_heartbeat_s: float | None = None
        # telemetry-facing outputs
        self.nav_roll_rad = 0.0
        self.target_bearing_rad = 0.0
        self.wp_distance_m = 0.0
        self.altitude_error_m = 0.0
        self.airspeed_error_m_s = 0.0
        self._target_ned: tuple[float, float, float] | None = None
        self._requested_mode = mode

    # ------------------------------------------------------------------ bookkeeping

    @property
    def mode_name(self) -> str:
        return MODE_NAMES.get(self.mode, str(self.mode))

    @property
    def mission_items(self) -> tuple[MissionItem, ...]:
        return self.mission.items

    @property
    def mission_seq(self) -> int:
        return self.mission.seq

    @property
    def mission_total(self) -> int:
        return len(self.mission.items)

    @property
    def mission_state(self) -> int:
        if len(self.mission_items) <= 1:
            return _C.MISSION_STATE_NO_MISSION
        if self.mission.done:
            return _C.MISSION_STATE_COMPLETE
        if self.mode == AUTO:
            return _C.MISSION_STATE_ACTIVE
        return _C.MISSION_STATE_PAUSED if self.mission_seq > 1 else _C.MISSION_STATE_NOT_STARTED

    def drain_events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def say(self, text: str, severity: int = _C.MAV_SEVERITY_INFO) -> None:
        """Queue a STATUSTEXT from outside the autopilot (e.g. a refused SETUP_SIGNING)."""
        self._text(text, severity)

    def _text(self, text: str, severity: int = _C.MAV_SEVERITY_INFO) -> None:
        self._events.append(Event("statustext", self._t_s, severity=severity, text=text))

    def _on_seq(self, seq: int) -> None:
        self._events.append(Event("mission_current", self._t_s, seq=seq))

    def _on_reached(self, seq: int) -> None:
        self._events.append(Event("item_reached", self._t_s, seq=seq))

    def _altitude_now(self) -> float:
        return -self._state.down_m if self._state is not None else 0.0

    def _pos_ne(self) -> tuple[float, float]:
        if self._state is None:
            return (self.home.north_m, self.home.east_m)
        return (self._state.north_m, self._state.east_m)

    def loiter_radius_m(self) -> float:
        return abs(self.params.get("WP_LOITER_RAD")) or 60.0

    def loiter_clockwise(self) -> bool:
        return self.params.get("WP_LOITER_RAD") >= 0

    def cruise_airspeed_m_s(self) -> float:
        if self._speed_override_m_s is not None:
            return self._speed_override_m_s
        return self.params.get("AIRSPEED_CRUISE")

    def home_altitude_m(self) -> float:
        """Home altitude above the origin (up)."""
        return -self.home.down_m if self.home is not None else 0.0

    # ------------------------------------------------------------------ requests

    def heartbeat_from(self, system_id: int, now_s: float) -> None:
        """A HEARTBEAT arrived from ``system_id`` (GCS-loss failsafe bookkeeping)."""
        if system_id == int(self.params.get("SYSID_MYGCS")):
            self._last_gcs_heartbeat_s = now_s
            if self.failsafe:
                self.failsafe = False
                self._text("GCS Failsafe Cleared")

    def arm(self) -> bool:
        if not self.armed:
            self.armed = True
            self._text("Throttle armed")
        return True

    def disarm(self, force: float = 0.0) -> bool:
        """Refused in flight unless ``force`` is ArduPilot's magic 21196 (returns False)."""
        if not self.armed:
            return True
        if force != _FORCE_DISARM_MAGIC:
            self._text("Rejecting disarm: flying", _C.MAV_SEVERITY_WARNING)
            return False
        self.armed = False
        self._text("Throttle disarmed")
        return True

    def set_home(self, north_m: float, east_m: float, altitude_m: float) -> None:
        """Move home (local NED, altitude above the origin); RTL re-targets it."""
        lat, lon, alt = ned_to_geodetic(north_m, east_m, -altitude_m, self.origin)
        self.home = Home(float(lat), float(lon), float(alt), north_m, east_m, -altitude_m)
        if self.mode == RTL:
            self._mode_target = self._rtl_target(self._altitude_now())

    def set_speed_override(self, airspeed_m_s: float | None) -> None:
        """DO_CHANGE_SPEED: cruise airspeed until changed (None: back to AIRSPEED_CRUISE)."""
        self._speed_override_m_s = airspeed_m_s

    def set_mode(self, mode: int) -> bool:
        """Switch mode (ArduPlane custom_mode number). False if unknown or not possible now."""
        if mode not in FLIGHT_MODES:
            return False
        if mode == AUTO and len(self.mission_items) <= 1:
            self._text("Mode change to AUTO failed: no mission", _C.MAV_SEVERITY_WARNING)
            return False
        entering = mode != self.mode
        self.mode = mode
        alt = self._altitude_now()
        pn, pe = self._pos_ne()
        self._mode_target = None
        if mode == GUIDED:
            if entering:
                self._guided = GuidedTarget(Target(pn, pe, alt))
        elif mode == LOITER:
            self._mode_target = Target(pn, pe, alt)
        elif mode == RTL:
            self._mode_target = self._rtl_target(alt)
        elif mode == TAKEOFF:
            self._mode_target = Target(
                pn, pe, max(alt, self.home_altitude_m() + _TAKEOFF_MIN_ALT_M)
            )
        elif mode == AUTO:
            self.mission.done = False
            seq = self.mission.seq
            self.mission.set_current(seq if 1 <= seq < len(self.mission_items) else 1)
            self._start_mission_at(self.mission.seq)
        self._hold_altitude_m = alt
        if entering:
            self._events.append(Event("mode_change", self._t_s, text=self.mode_name))
        return True

    def reboot(self, boot_mode: int) -> None:
        """An in-flight (watchdog-style) reboot: home, mission and its current item and the
        armed state are kept, as ArduPilot keeps them; the guided target, the speed override,
        the bank override and the failsafe timers are lost; the mode is ``boot_mode``."""
        self._guided = None
        self._speed_override_m_s = None
        self._bank_override = None
        self._last_gcs_heartbeat_s = None
        self.failsafe = False
        self.mode = MANUAL if boot_mode != MANUAL else CIRCLE  # so that boot_mode is entered
        if not self.set_mode(boot_mode):
            self.set_mode(MANUAL)

    def _rtl_target(self, current_alt: float) -> Target:
        rtl_alt = self.params.get("RTL_ALTITUDE")
        alt = current_alt if rtl_alt < 0 else self.home_altitude_m() + rtl_alt
        return Target(self.home.north_m, self.home.east_m, alt)

    # -- mission -------------------------------------------------------------------------

    def set_mission(self, items: tuple[MissionItem, ...]) -> None:
        """A new mission was stored (seq 0 = home). Keeps the cursor when still valid."""
        self.mission.load(items)
        if self.mode == AUTO:
            if len(self.mission_items) <= 1:
                self.set_mode(RTL)
            else:
                self.mission.set_current(self.mission.seq)
                self._start_mission_at(self.mission.seq)

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT. False if out of range."""
        if not self.mission.set_current(seq):
            return False
        if self.mode == AUTO:
            self._start_mission_at(self.mission.seq)
        return True

    def start_mission(self) -> bool:
        """MISSION_START: AUTO from the current item."""
        return self.set_mode(AUTO)

    def _start_mission_at(self, seq: int) -> None:
        if not self.mission.start(seq, self._pos_ne(), self._altitude_now()):
            self._mission_complete()

    def _mission_complete(self) -> None:
        if self.mode == AUTO:
            self.set_mode(RTL)
            self.mission.done = True
            self._text("Mission complete, changing mode to RTL")

    # -- guided ----------------------------------------------------------------------------

    def _guided_now(self) -> GuidedTarget:
        """The guided target, or one at the current position and altitude (before GUIDED)."""
        if self._guided is not None:
            return self._guided
        pn, pe = self._pos_ne()
        return GuidedTarget(Target(pn, pe, self._altitude_now()))

    def guided_reposition(
        self,
        north_m: float,
        east_m: float,
        altitude_m: float,
        radius_m: float | None = None,
        clockwise: bool | None = None,
    ) -> None:
        """Fly to and circle this point (GUIDED must be active or being entered); cancels a
        heading and an altitude slew, keeps the airspeed demand."""
        g = self._guided_now()
        point = Target(north_m, east_m, altitude_m, radius_m, clockwise)
        self._guided = replace(g, point=point, heading=None, altitude=None)

    def guided_heading(self, course_rad: float, lateral_accel_m_s2: float) -> None:
        """Hold a course (radians) with at most ``lateral_accel_m_s2`` (>= 1e3: no limit);
        the point moves to here at the current altitude demand."""
        accel = max(lateral_accel_m_s2, 0.05)
        max_roll = math.atan2(accel, 9.80665) if accel < 1e3 else math.inf
        g = self._guided_now()
        pn, pe = self._pos_ne()
        point = Target(pn, pe, g.point.altitude_m)
        self._guided = replace(g, point=point, heading=Heading(course_rad, max_roll))

    def guided_roll(self, roll_rad: float, now_s: float, hold_s: float = 3.0) -> None:
        """SET_ATTITUDE_TARGET in GUIDED: hold this bank for ``hold_s`` (ArduPlane: 3 s), then
        back to the guided target."""
        limit = math.radians(self.params.get("ROLL_LIMIT_DEG"))
        self._bank_override = BankOverride(max(-limit, min(limit, roll_rad)), now_s + hold_s)

    def guided_speed(self, airspeed_m_s: float, accel_m_s2: float) -> None:
        """New airspeed demand, slewed at ``accel_m_s2`` (0: at once) from the current one."""
        g = self._guided_now()
        rate = abs(accel_m_s2) if accel_m_s2 else 0.0
        if g.airspeed is None:
            current, t_s = self.cruise_airspeed_m_s(), None
        else:
            current, t_s = g.airspeed.value, g.airspeed.t_s
        value = airspeed_m_s if rate == 0.0 else current
        self._guided = replace(g, airspeed=Slew(value, airspeed_m_s, rate, t_s))

    def guided_altitude(self, altitude_m: float, rate_m_s: float = 0.0) -> None:
        """New guided altitude (above the origin); ``rate_m_s`` 0 = step."""
        g = self._guided_now()
        if rate_m_s and math.isfinite(rate_m_s):
            slew = Slew(g.point.altitude_m, altitude_m, abs(rate_m_s), g.step_t_s)
            self._guided = replace(g, altitude=slew)
        else:
            point = replace(g.point, altitude_m=altitude_m)
            self._guided = replace(g, point=point, altitude=None)

    def change_mission_altitude(self, altitude_m: float) -> None:
        """MISSION_ITEM current=3: change the current target's altitude."""
        if self.mode == GUIDED:
            self.guided_altitude(altitude_m)
        elif self.mode == AUTO:
            self.mission.change_altitude(altitude_m)
        elif self._mode_target is not None:
            self._mode_target = replace(self._mode_target, altitude_m=altitude_m)

    # ------------------------------------------------------------------ control step

    def _loiter_demand(self, target: Target, airspeed: float) -> Loiter:
        radius = target.radius_m or self.loiter_radius_m()
        cw = self.loiter_clockwise() if target.clockwise is None else target.clockwise
        return Loiter(target.altitude_m, airspeed, (target.north_m, target.east_m), radius, cw)

    def update(self, state) -> NavDemand:
        """One control step at sim time ``state.t_s``: advance the mode logic, return the
        demand for the navigation and flight controllers."""
        self._t_s = state.t_s
        self._state = state
        if self._requested_mode is not None:
            mode, self._requested_mode = self._requested_mode, None
            if not self.set_mode(mode):
                self.set_mode(LOITER)
        self._check_failsafe(state.t_s)
        cruise = self.cruise_airspeed_m_s()
        mode = self.mode
        demand: NavDemand
        target: Target | None = None
        if mode == AUTO:
            if not self.mission.step(state, self.loiter_radius_m()):
                self._mission_complete()
                return self.update(state)
            target = self.mission.target
            cruise = self.cruise_airspeed_m_s()  # DO_CHANGE_SPEED may just have acted
            if self.mission.nav_item.command == CMD_NAV_WAYPOINT:
                next_ne = (target.north_m, target.east_m)
                demand = Leg(target.altitude_m, cruise, self.mission.prev_ne, next_ne)
            else:
                demand = self._loiter_demand(target, cruise)
        elif mode == GUIDED:
            demand, target = self._guided_demand(state.t_s, cruise)
        elif mode in (LOITER, RTL, TAKEOFF):
            target = self._mode_target
            demand = self._loiter_demand(target, cruise)
        elif mode == CIRCLE:
            roll = math.radians(self.params.get("ROLL_LIMIT_DEG")) / 3.0
            demand = Bank(self._hold_altitude_m, cruise, roll)
        elif mode == FBWA:
            demand = Bank(self._hold_altitude_m, cruise, 0.0)
        else:
            demand = Manual(self._hold_altitude_m, cruise)
        self._update_outputs(state, demand, target)
        return demand

    def _guided_demand(self, t_s: float, cruise: float) -> tuple[NavDemand, Target | None]:
        """GUIDED's demand at ``t_s`` (slews stepped) and the point it flies to, if any."""
        g = self._guided = self._guided_now().stepped(t_s)
        speed = cruise if g.airspeed is None else g.airspeed.value
        altitude = g.point.altitude_m
        bank = self._bank_override
        if bank is not None and t_s < bank.until_s:
            return Bank(altitude, speed, bank.roll_rad), None
        if g.heading is not None:
            return Course(altitude, speed, g.heading.course_rad, g.heading.max_roll_rad), None
        return self._loiter_demand(g.point, speed), g.point

    def _update_outputs(self, state, demand: NavDemand, target: Target | None) -> None:
        self.altitude_error_m = demand.altitude_m - state.altitude_m
        self.airspeed_error_m_s = demand.airspeed_m_s - state.airspeed_m_s
        if target is not None:
            dn, de = target.north_m - state.north_m, target.east_m - state.east_m
            self.wp_distance_m = math.hypot(dn, de)
            self.target_bearing_rad = math.atan2(de, dn)
            self._target_ned = (target.north_m, target.east_m, -target.altitude_m)
        else:
            self.wp_distance_m = 0.0
            self.target_bearing_rad = demand.course_rad if isinstance(demand, Course) else 0.0
            self._target_ned = None

    @property
    def target_ned(self) -> tuple[float, float, float] | None:
        """The point being flown to / circled (north, east, down), or None."""
        return self._target_ned

    @property
    def target_global(self) -> tuple[float, float, float] | None:
        """The target as (lat_deg, lon_deg, alt_amsl_m) (computed on demand)."""
        ned = self.target_ned
        if ned is None:
            return None
        lat, lon, alt = ned_to_geodetic(ned[0], ned[1], ned[2], self.origin)
        return float(lat), float(lon), float(alt)

    def _check_failsafe(self, now_s: float) -> None:
        if self.params.get("FS_GCS_ENABL") < 1 or self._last_gcs_heartbeat_s is None:
            return
        if self.failsafe:
            return
        if now_s - self._last_gcs_heartbeat_s > self.params.get("FS_LONG_TIMEOUT"):
            self.failsafe = True
            self._text("GCS Failsafe On: RTL", _C.MAV_SEVERITY_CRITICAL)
            if self.mode not in (RTL, MANUAL):
                self.set_mode(RTL)
