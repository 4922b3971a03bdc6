"""The SITL's PX4 fixed-wing personality (``swerve sitl --autopilot px4``).

The same JSBSim aircraft, navigation law and flight controllers as the ArduPlane emulator fly
underneath; this module changes what the vehicle *is* on MAVLink: its HEARTBEAT, its modes
and their rules, its mission convention, its parameters, its command answers, PX4's offboard
mode for fixed-wing and the offboard-loss failsafe. :class:`Px4Autopilot` subclasses
:class:`fdm.autopilot.Autopilot` (its mode logic, mission runner and targets are reused),
:class:`Px4CommandHandler` subclasses :class:`fdm.commands.CommandHandler`;
:func:`fdm.personality.personality` bundles them with :data:`PX4_PARAMS` for
:class:`fdm.sim.Sitl`.

Pure: time is sim (vehicle) time handed in (``state.t_s``, ``now_s``); no sockets, no clocks.

PX4 facts relied on (PX4-Autopilot main unless a version is named; MAVSDK main):

- HEARTBEAT: autopilot MAV_AUTOPILOT_PX4, custom_mode = main mode << 16 | sub mode << 24
  (``mission.conventions.px4_custom_mode``, PX4 ``px4_custom_mode.h``); base_mode has
  CUSTOM_MODE_ENABLED, SAFETY_ARMED when armed, and AUTO_ENABLED | GUIDED_ENABLED |
  STABILIZE_ENABLED in the auto modes and offboard; system_status CRITICAL in a failsafe.
- Mode changes: MAV_CMD_DO_SET_MODE (param1 base mode with CUSTOM_MODE_ENABLED, param2 main,
  param3 sub) and SET_MODE (packed custom_mode); a mode that cannot run now is answered
  MAV_RESULT_TEMPORARILY_REJECTED with STATUSTEXT "Switching to <mode> is currently not
  available" (``Commander::printRejectMode``). MAVSDK sends DO_SET_MODE for Action.hold /
  return_to_launch, Mission.start_mission and Offboard.start (``system_impl.cpp``
  ``make_command_px4_mode``); Action.arm first switches a PX4 in MISSION or RTL to HOLD
  (``action_impl.cpp``); Action.goto_location switches to HOLD and sends COMMAND_INT
  DO_REPOSITION (MAV_FRAME_GLOBAL_INT, param2 MAV_DO_REPOSITION_FLAGS_CHANGE_MODE).
- Offboard entry: the setpoint stream must already run — "the message must be sent for at
  least 1 second before PX4 will ... switch to offboard mode when flying" (docs.px4.io
  flight_modes/offboard, v1.14-main) and the last setpoint must be younger than COM_OF_LOSS_T
  (``HealthAndArmingChecks/checks/offboardCheck.cpp``: offboard available while
  ``now < last + COM_OF_LOSS_T``). Here: entry needs a stream (no gap >= COM_OF_LOSS_T) that
  began >= :data:`OFFBOARD_STREAM_MIN_S` ago and a last setpoint younger than COM_OF_LOSS_T.
- Offboard loss (``commander/failsafe/failsafe.cpp`` ``checkModeFallback`` and
  ``fromOffboardLossActParam``, ``failsafe.h``): COM_OBL_RC_ACT 0 Position, 1 Altitude, 2
  Stabilized, 3 Return, 4 Land, 5 Hold, 6 Terminate, 7 Disarm; default 0 (Position). The first
  three are manual-control fallbacks: with the manual control (RC) signal lost they are replaced
  by NAV_RCL_ACT's action (``manualControlLossFallbackAction``; NAV_RCL_ACT 1 Hold, 2 Return — its
  default, ``commander_params.c`` — 3 Land, 5 Terminate, 6 Disarm). This SITL has no RC, so the
  default (Position) means NAV_RCL_ACT's action: Return. The fallback is immediate (no
  COM_FAIL_ACT_T hold delay: the mode fallback allows user takeover "Always"), clears when the
  condition clears (a fresh setpoint stream puts the vehicle back in OFFBOARD while the user's
  intended mode is still OFFBOARD), and any mode change by a GCS takes over. The STATUSTEXT is
  PX4's ``mavlink_log_critical`` text "Failsafe activated" (``failsafe/framework.cpp``
  ``notifyUser``; the richer text travels as a PX4 event, which is not emulated).
- NAV_LOITER_RAD: 80 m, 25..1000 (``navigator/navigator_params.c``), the loiter radius of
  Hold, Return and offboard position setpoints. COM_OF_LOSS_T default 1 s
  (``mission.conventions.PX4_COM_OF_LOSS_T_DEFAULT_S``), 0..60 s.
- Parameters go on the wire as PX4 sends them: int32 values bytewise in ``param_value``
  (MAVSDK decodes bytewise for every autopilot but ArduPilot, ``mavlink_parameter_client``),
  AUTOPILOT_VERSION advertises MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE.
- Missions: no home item — seq 0 is the first mission item; MISSION_CURRENT counts every item
  and reports mission_state; MISSION_ITEM_REACHED per item; a finished fixed-wing mission
  loiters at its last waypoint in MISSION mode ("Mission finished, loitering"); home is
  HOME_POSITION. MAVSDK's Mission plugin uploads NAV_WAYPOINTs in
  MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (param1 hold time, param2 acceptance radius) with no home
  item and decides "finished" from MISSION_STATE_COMPLETE (``mission_impl.cpp``).

Modes (``mission.conventions.PX4_MODES``) and how they are flown:

- MISSION (AUTO.MISSION): the mission from the current item, as :mod:`fdm.mission_runner`
  flies it; at its end the aircraft loiters about the last waypoint at NAV_LOITER_RAD and
  stays in MISSION. Refused without a mission. A scenario that starts in AUTO starts in
  MISSION (``--mode AUTO`` is MISSION; ``LOITER`` is HOLD).
- HOLD (AUTO.LOITER): loiter about the position where it was entered at NAV_LOITER_RAD,
  clockwise, at the entry altitude; DO_REPOSITION moves the loiter point.
- RTL (AUTO.RTL): fly home at max(current altitude, home + RTL_RETURN_ALT) and loiter there at
  NAV_LOITER_RAD. Not modelled: PX4's descent to RTL_DESCEND_ALT, mission landings, rally
  points as return destinations, landing.
- OFFBOARD: flies the latest setpoint (SET_POSITION_TARGET_GLOBAL_INT or _LOCAL_NED), see
  :func:`offboard_demand`.
- MANUAL, ALTCTL, POSCTL, ACRO, STABILIZED (need manual control, which this SITL does not
  have), TAKEOFF, LAND, READY (no ground handling) are refused (TEMPORARILY_REJECTED).

Offboard setpoints (contract with the companion, ``swerve fly --autopilot px4``):

- SET_POSITION_TARGET_GLOBAL_INT in MAV_FRAME_GLOBAL_INT (alt AMSL) or
  MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (alt above home); the terrain frames are taken as above home
  (``mission.conventions.altitude_amsl_m``'s rule); the non-INT global frames likewise.
  SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_NED about the local frame origin (the
  origin LOCAL_POSITION_NED reports). type_mask = POSITION_TARGET_TYPEMASK (1/2/4 x/y/z ignore,
  8/16/32 vx/vy/vz, 64/128/256 ax/ay/az, 512 force, 1024 yaw, 2048 yaw rate). As in PX4, a
  vector counts only when all three of its components are given: position needs x, y and z
  (bits 1, 2, 4 clear), velocity vx, vy and vz (8, 16, 32 clear), acceleration ax, ay and az
  (64, 128, 256 clear, 512 clear) — so send vz and az (0 is fine), or the velocity /
  acceleration is ignored. vz, az, yaw and yaw rate are then not used by a fixed-wing.
- position only -> loiter about the point at NAV_LOITER_RAD, clockwise (PX4 flies to the
  point and loiters once there; here the loiter law's capture flies straight to the circle);
  position + velocity -> track the straight line through the point along the velocity's
  horizontal direction (the path tangent: PX4's ``control_auto_path`` /
  ``navigatePathTangent`` in ``fw_pos_control``); + acceleration -> the path curvature
  kappa = a_perp / |v|^2 (a_perp the horizontal acceleration's component perpendicular to the
  horizontal velocity, + to the right; PX4 carries it as a signed loiter radius |v|^2/|a_perp|
  and gives NPFG 1/radius) as a lateral-acceleration (roll) feed-forward kappa.V^2 (V ground
  speed; NPFG's own feed-forward differs in detail, the L1 law tracks the line here); velocity
  only -> fly that course over ground at the altitude held when velocity-only setpoints began.
  Altitude: the setpoint's. Airspeed: the cruise airspeed (FW_AIRSPD_TRIM or DO_CHANGE_SPEED's;
  PX4 offboard sets no cruising speed either).
- Any valid setpoint counts as proof of life in any mode (the stream is expected to run
  before the switch); a setpoint with nothing usable (every position and velocity ignored),
  a bad frame or a non-finite value is dropped and counted (``bad_setpoints``).

Not modelled: RC and the manual modes, data-link-loss failsafe (NAV_DLL_ACT), geofence
actions, COM_OBL_RC_ACT 4 (Land), 6 (Terminate), 7 (Disarm) and NAV_RCL_ACT other than 1/2
(PARAM_SET answers the unchanged value), offboard attitude/rate/thrust setpoints, PX4 events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fdm.autopilot import AUTO, LOITER, MANUAL, RTL, Autopilot, Event
from fdm.commands import ACCEPTED, DENIED, CommandHandler, _Cmd, _finite
from fdm.mission_runner import Target
from fdm.navigation import Course, Loiter, NavDemand, Path
from fdm.params import INT32, REAL32, ParamSpec
from mission.conventions import (
    AUTOPILOT_PX4,
    GLOBAL_FRAMES,
    PX4_COM_OF_LOSS_T_DEFAULT_S,
    PX4_MODES,
    altitude_above_origin_m,
    px4_custom_mode,
    px4_mode_from_custom,
    px4_mode_name,
)
from mission.files import home_item
from mission.frames import geodetic_to_ned
from mission.items import MissionItem

__all__ = [
    "OFFBOARD",
    "OFFBOARD_STREAM_MIN_S",
    "PX4_PARAMS",
    "PX4_PARAM_ALIASES",
    "PX4_START_MODES",
    "CAPABILITIES",
    "FLIGHT_SW_VERSION",
    "OffboardSetpoint",
    "OffboardStream",
    "Px4Autopilot",
    "Px4CommandHandler",
    "offboard_demand",
    "setpoint_from_message",
]

_C = mavlink
TEMPORARILY_REJECTED = _C.MAV_RESULT_TEMPORARILY_REJECTED

#: The internal mode number of OFFBOARD (not an ArduPlane mode; the flown modes reuse the
#: ArduPlane emulator's numbers: MISSION is AUTO, HOLD is LOITER, RTL is RTL).
OFFBOARD = 1006
#: PX4 mode name -> the internal mode that flies it (the modes this SITL flies).
FLOWN: dict[str, int] = {"MISSION": AUTO, "HOLD": LOITER, "RTL": RTL, "OFFBOARD": OFFBOARD}
_NAME_OF = {internal: name for name, internal in FLOWN.items()}
_NAME_OF[MANUAL] = "MANUAL"  # only while booting (Autopilot starts in MANUAL until the 1st step)
#: ``--mode`` names for px4 -> internal mode (OFFBOARD is not a start mode: it needs a stream).
PX4_START_MODES: dict[str, int] = {"MISSION": AUTO, "HOLD": LOITER, "RTL": RTL, "AUTO": AUTO,
                                   "LOITER": LOITER}  # fmt: skip
#: PX4's names of its navigation states in "Switching to ... is currently not available".
_NAV_STATE_NAMES = {
    "MANUAL": "Manual",
    "ALTCTL": "Altitude",
    "POSCTL": "Position",
    "MISSION": "Mission",
    "HOLD": "Hold",
    "RTL": "Return",
    "ACRO": "Acro",
    "OFFBOARD": "Offboard",
    "STABILIZED": "Stabilized",
    "TAKEOFF": "Takeoff",
    "LAND": "Land",
    "READY": "Hold",
}
#: The minimum age of the setpoint stream for entering OFFBOARD (docs.px4.io: 1 s).
OFFBOARD_STREAM_MIN_S = 1.0
_STREAM_EPS_S = 1e-6
_FORCE_DISARM_MAGIC = 21196.0
_AUTO_FLAGS = (
    _C.MAV_MODE_FLAG_AUTO_ENABLED
    | _C.MAV_MODE_FLAG_GUIDED_ENABLED
    | _C.MAV_MODE_FLAG_STABILIZE_ENABLED
)

#: COM_OBL_RC_ACT values (failsafe.h offboard_loss_failsafe_mode) this SITL models.
OBL_POSITION, OBL_ALTITUDE, OBL_STABILIZED, OBL_RETURN, OBL_HOLD = 0, 1, 2, 3, 5
#: NAV_RCL_ACT values (gcs_connection_loss_failsafe_mode) this SITL models.
RCL_HOLD, RCL_RETURN = 1, 2

#: PX4's parameters as this SITL honours them (names, types and, where a PX4 default is
#: flown, its default; the flight-tuning ones keep the emulator's defaults, see each text).
PX4_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("MAV_SYS_ID", 1, INT32, 1, 255, "MAVLink system id of this vehicle"),
    ParamSpec("NAV_LOITER_RAD", 80, REAL32, 25, 1000, "loiter radius (Hold, Return, offboard), m"),
    ParamSpec("NAV_ACC_RAD", 10, REAL32, 0.05, 200, "default waypoint acceptance radius, m"),
    ParamSpec("FW_AIRSPD_TRIM", 23, REAL32, 5, 100, "cruise (trim) airspeed, m/s"),
    ParamSpec("FW_AIRSPD_MIN", 16, REAL32, 5, 100, "minimum commanded airspeed, m/s"),
    ParamSpec("FW_AIRSPD_MAX", 32, REAL32, 5, 100, "maximum commanded airspeed, m/s"),
    ParamSpec("FW_R_LIM", 45, REAL32, 5, 75, "bank limit, deg (PX4's default: 50)"),
    ParamSpec("FW_P_LIM_MAX", 20, REAL32, 1, 60, "maximum pitch demand, deg (PX4's: 30)"),
    ParamSpec("FW_P_LIM_MIN", -25, REAL32, -60, -1, "minimum pitch demand, deg (PX4's: -30)"),
    ParamSpec("NPFG_PERIOD", 20, REAL32, 1, 60, "path-following period, s (PX4's: 10)"),
    ParamSpec("RTL_RETURN_ALT", 60, REAL32, 0, 10000, "minimum return altitude above home, m"),
    ParamSpec("COM_OF_LOSS_T", PX4_COM_OF_LOSS_T_DEFAULT_S, REAL32, 0, 60,
              "offboard setpoint loss timeout, s (vehicle time)"),
    ParamSpec("COM_OBL_RC_ACT", OBL_POSITION, INT32, 0, 7,
              "offboard loss action: 0 Position, 1 Altitude, 2 Stabilized (no RC here: "
              "NAV_RCL_ACT's action), 3 Return, 5 Hold",
              allowed=(OBL_POSITION, OBL_ALTITUDE, OBL_STABILIZED, OBL_RETURN, OBL_HOLD)),
    ParamSpec("NAV_RCL_ACT", RCL_RETURN, INT32, 1, 7,
              "manual control loss action: 1 Hold, 2 Return", allowed=(RCL_HOLD, RCL_RETURN)),
)  # fmt: skip
#: The shared flight code's (ArduPlane) parameter names -> PX4's.
PX4_PARAM_ALIASES: dict[str, str] = {
    "SYSID_THISMAV": "MAV_SYS_ID",
    "WP_LOITER_RAD": "NAV_LOITER_RAD",
    "WP_RADIUS": "NAV_ACC_RAD",
    "AIRSPEED_CRUISE": "FW_AIRSPD_TRIM",
    "AIRSPEED_MIN": "FW_AIRSPD_MIN",
    "AIRSPEED_MAX": "FW_AIRSPD_MAX",
    "ROLL_LIMIT_DEG": "FW_R_LIM",
    "PTCH_LIM_MAX_DEG": "FW_P_LIM_MAX",
    "PTCH_LIM_MIN_DEG": "FW_P_LIM_MIN",
    "NAVL1_PERIOD": "NPFG_PERIOD",
    "RTL_ALTITUDE": "RTL_RETURN_ALT",
}

#: AUTOPILOT_VERSION capabilities: what PX4 reports and this SITL honours.
CAPABILITIES = (
    _C.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | _C.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | _C.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | _C.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | _C.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | _C.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | _C.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | _C.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
#: v1.15.4, official, packed as PX4 packs flight_sw_version.
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (4 << 8) | _C.FIRMWARE_VERSION_TYPE_OFFICIAL

_IGNORE_X, _IGNORE_Y, _IGNORE_Z = 1, 2, 4
_IGNORE_VX, _IGNORE_VY, _IGNORE_VZ = 8, 16, 32
_IGNORE_AX, _IGNORE_AY, _IGNORE_AZ = 64, 128, 256
_FORCE = 512
_MIN_SPEED_M_S = 0.1  # a horizontal velocity below this gives no direction


# ------------------------------------------------------------------ setpoints


@dataclass(frozen=True)
class OffboardSetpoint:
    """One offboard setpoint in the local frame (about the scenario origin, SI): horizontal
    position (north, east) or None, altitude above the origin (up) or None, horizontal
    velocity (north, east) or None, horizontal acceleration (north, east) or None."""

    position_ne: tuple[float, float] | None = None
    altitude_m: float | None = None
    velocity_ne: tuple[float, float] | None = None
    accel_ne: tuple[float, float] | None = None

    @property
    def empty(self) -> bool:
        return self.position_ne is None and self.altitude_m is None and self.velocity_ne is None


def setpoint_from_message(msg, origin, home_above_origin_m: float) -> OffboardSetpoint:
    """SET_POSITION_TARGET_GLOBAL_INT / SET_POSITION_TARGET_LOCAL_NED -> an
    :class:`OffboardSetpoint`. As PX4 (a vector is used only when all three of its components
    are: ``Vector3f(...).isAllFinite()`` in the fixed-wing position controller's offboard
    conversion): the position only with x, y and z given, the velocity only with vx, vy and
    vz, the acceleration only with ax, ay and az (and not the force flag); vz and az are then
    not used further by a fixed-wing. Raises ValueError for a frame this SITL does not take or
    a used field that is not finite / out of range."""
    mask = int(msg.type_mask)
    kind = msg.get_type()
    use_position = not mask & (_IGNORE_X | _IGNORE_Y | _IGNORE_Z)
    position = altitude = None
    if kind == "SET_POSITION_TARGET_GLOBAL_INT":
        frame = int(msg.coordinate_frame)
        if frame not in GLOBAL_FRAMES:
            raise ValueError(f"coordinate_frame {frame} is not a global frame")
        if use_position:
            if not (abs(msg.lat_int) <= 900_000_000 and abs(msg.lon_int) <= 1_800_000_000):
                raise ValueError("lat_int/lon_int out of range")
            if not _finite(msg.alt):
                raise ValueError("alt is not finite")
            n, e, _ = geodetic_to_ned(
                msg.lat_int * 1e-7, msg.lon_int * 1e-7, origin.alt_amsl_m, origin
            )
            position = (float(n), float(e))
            altitude = altitude_above_origin_m(
                frame,
                msg.alt,
                origin_alt_amsl_m=origin.alt_amsl_m,
                home_above_origin_m=home_above_origin_m,
            )
    elif kind == "SET_POSITION_TARGET_LOCAL_NED":
        if int(msg.coordinate_frame) != _C.MAV_FRAME_LOCAL_NED:
            raise ValueError(f"coordinate_frame {msg.coordinate_frame} is not MAV_FRAME_LOCAL_NED")
        if use_position:
            if not _finite(msg.x, msg.y, msg.z):
                raise ValueError("x/y/z not finite")
            position, altitude = (float(msg.x), float(msg.y)), -float(msg.z)
    else:
        raise ValueError(f"{kind} is not an offboard position setpoint")
    velocity = accel = None
    if not mask & (_IGNORE_VX | _IGNORE_VY | _IGNORE_VZ):
        if not _finite(msg.vx, msg.vy, msg.vz):
            raise ValueError("vx/vy/vz not finite")
        velocity = (float(msg.vx), float(msg.vy))
    if not mask & (_IGNORE_AX | _IGNORE_AY | _IGNORE_AZ | _FORCE):
        if not _finite(msg.afx, msg.afy, msg.afz):
            raise ValueError("afx/afy/afz not finite")
        accel = (float(msg.afx), float(msg.afy))
    return OffboardSetpoint(position, altitude, velocity, accel)


def path_curvature(velocity_ne: tuple[float, float], accel_ne: tuple[float, float]) -> float:
    """kappa = a_perp / |v|^2 (1/m, + turning right) of a path with horizontal velocity and
    acceleration (north, east); 0 below :data:`_MIN_SPEED_M_S`."""
    vn, ve = velocity_ne
    speed = math.hypot(vn, ve)
    if speed < _MIN_SPEED_M_S:
        return 0.0
    a_perp = (vn * accel_ne[1] - ve * accel_ne[0]) / speed  # + : right of the velocity
    return a_perp / (speed * speed)


def offboard_demand(
    sp: OffboardSetpoint,
    *,
    airspeed_m_s: float,
    hold_altitude_m: float,
    loiter_radius_m: float,
    course_now_rad: float,
) -> tuple[NavDemand, Target | None]:
    """What OFFBOARD flies for setpoint ``sp`` (module docstring) and the point it flies
    about, if any. ``hold_altitude_m``: the altitude when ``sp`` has none;
    ``course_now_rad``: the course kept when ``sp`` gives neither a point nor a velocity."""
    alt = sp.altitude_m if sp.altitude_m is not None else hold_altitude_m
    velocity = sp.velocity_ne
    moving = velocity is not None and math.hypot(*velocity) >= _MIN_SPEED_M_S
    if sp.position_ne is not None:
        target = Target(sp.position_ne[0], sp.position_ne[1], alt, loiter_radius_m, True)
        if not moving:
            demand = Loiter(alt, airspeed_m_s, sp.position_ne, loiter_radius_m, True)
            return demand, target
        kappa = path_curvature(velocity, sp.accel_ne) if sp.accel_ne is not None else 0.0
        speed = math.hypot(*velocity)
        direction = (velocity[0] / speed, velocity[1] / speed)
        return Path(alt, airspeed_m_s, sp.position_ne, direction, kappa), target
    if moving:
        return Course(alt, airspeed_m_s, math.atan2(velocity[1], velocity[0])), None
    return Course(alt, airspeed_m_s, course_now_rad), None


class OffboardStream:
    """The offboard setpoint stream's timing (vehicle time): when it began (no gap of
    COM_OF_LOSS_T or more since) and the last setpoint."""

    def __init__(self) -> None:
        self.first_s: float | None = None
        self.last_s: float | None = None

    def received(self, now_s: float, loss_t_s: float) -> None:
        if self.last_s is None or now_s - self.last_s >= loss_t_s:
            self.first_s = now_s
        self.last_s = now_s

    def recent(self, now_s: float, loss_t_s: float) -> bool:
        """PX4's offboard availability: the last setpoint is younger than COM_OF_LOSS_T."""
        return self.last_s is not None and now_s < self.last_s + loss_t_s

    def can_enter(self, now_s: float, loss_t_s: float) -> bool:
        """Recent and streaming for at least :data:`OFFBOARD_STREAM_MIN_S`."""
        return (
            self.recent(now_s, loss_t_s)
            and now_s - self.first_s >= OFFBOARD_STREAM_MIN_S - _STREAM_EPS_S
        )

    def reset(self) -> None:
        self.first_s = self.last_s = None


# ------------------------------------------------------------------ the mode logic


class Px4Autopilot(Autopilot):
    """PX4's modes over the shared mode logic. ``mission`` is in PX4's convention (seq 0 =
    the first item); internally the :class:`fdm.mission_runner.MissionRunner` keeps a home
    item at index 0 (so wire seq = runner seq - 1), which is never flown or sent."""

    def __init__(self, origin, params, *, home_ne=(0.0, 0.0), mode=AUTO, armed=True,
                 mission: tuple[MissionItem, ...] = ()) -> None:  # fmt: skip
        super().__init__(origin, params, home_ne=home_ne, mode=mode, armed=armed, mission=())
        self.mission.on_text = self._mission_text
        self.mission.load(self._internal(tuple(mission)))
        self.offboard = OffboardStream()
        self.setpoint: OffboardSetpoint | None = None
        self._setpoint_hold_alt_m = 0.0
        self.intended_mode: int | None = None  # PX4's "user intended mode"
        self._finished: Target | None = None  # a finished mission's loiter

    # -- conventions -------------------------------------------------------------------------

    def _internal(self, items: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
        home = self.home
        return (home_item(home.lat_deg, home.lon_deg, home.alt_amsl_m), *items)

    def _mission_text(self, text: str, severity: int = _C.MAV_SEVERITY_INFO) -> None:
        if not text.startswith("Reached waypoint"):  # ArduPlane's text; PX4 sends none
            self._text(text, severity)

    def _on_seq(self, seq: int) -> None:
        self._events.append(Event("mission_current", self._t_s, seq=max(seq - 1, 0)))

    def _on_reached(self, seq: int) -> None:
        self._events.append(Event("item_reached", self._t_s, seq=max(seq - 1, 0)))

    @property
    def mode_name(self) -> str:
        return _NAME_OF.get(self.mode, str(self.mode))

    @property
    def custom_mode(self) -> int:
        return px4_custom_mode(PX4_MODES[self.mode_name]) if self.mode in _NAME_OF else 0

    @property
    def mission_seq(self) -> int:
        return max(self.mission.seq - 1, 0)

    @property
    def mission_total(self) -> int:
        return max(len(self.mission.items) - 1, 0)

    @property
    def mission_state(self) -> int:
        if self.mission_total == 0:
            return _C.MISSION_STATE_NO_MISSION
        if self.mission.done:
            return _C.MISSION_STATE_COMPLETE
        if self.mode == AUTO:
            return _C.MISSION_STATE_ACTIVE
        return _C.MISSION_STATE_PAUSED if self.mission_seq > 0 else _C.MISSION_STATE_NOT_STARTED

    def heartbeat_fields(self) -> tuple[int, int, int, int]:
        """(autopilot, base_mode, custom_mode, system_status) of PX4's HEARTBEAT."""
        base = _C.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.mode in FLOWN.values():
            base |= _AUTO_FLAGS
        if self.armed:
            base |= _C.MAV_MODE_FLAG_SAFETY_ARMED
        status = _C.MAV_STATE_ACTIVE if self.armed else _C.MAV_STATE_STANDBY
        if self.failsafe:
            status = _C.MAV_STATE_CRITICAL
        return AUTOPILOT_PX4, base, self.custom_mode, status

    def mission_current_fields(self) -> tuple[int, int, int, int]:
        """(seq, total, mission_state, mission_mode) of MISSION_CURRENT, PX4's convention."""
        mission_mode = 1 if self.mode == AUTO else 2
        return self.mission_seq, self.mission_total, self.mission_state, mission_mode

    # -- requests ----------------------------------------------------------------------------

    def observe_time(self, now_s: float) -> None:
        """A request is handled at vehicle time ``now_s`` (between control steps): mode rules
        and the events they raise use it."""
        if now_s > self._t_s:
            self._t_s = now_s

    def heartbeat_from(self, system_id: int, now_s: float) -> None:
        """No data-link-loss failsafe is modelled (NAV_DLL_ACT)."""

    def disarm(self, force: float = 0.0) -> bool:
        if not self.armed:
            return True
        if force != _FORCE_DISARM_MAGIC:
            self._text("Disarming denied: not landed", _C.MAV_SEVERITY_CRITICAL)
            return False
        self.armed = False
        return True

    def arm(self) -> bool:
        self.armed = True
        return True

    def set_mission(self, items: tuple[MissionItem, ...]) -> None:
        """A new mission (PX4 convention): the cursor goes back to its first item."""
        self._finished = None
        self.mission.done = False
        super().set_mission(self._internal(tuple(items)))
        if len(self.mission.items) > 1:
            self.set_current(0)

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT with PX4's seq (0 = first item)."""
        if not 0 <= seq < self.mission_total:
            return False
        self._finished = None
        return super().set_current(seq + 1)

    def mode_unavailable(self, name: str) -> None:
        """Say, as PX4 does, that switching to PX4 mode ``name`` is refused."""
        label = _NAV_STATE_NAMES.get(name, name)
        self._text(f"Switching to {label} is currently not available", _C.MAV_SEVERITY_CRITICAL)

    def set_mode(self, mode: int) -> bool:
        """A mode change asked for (a GCS, the start mode): it becomes the intended mode and
        takes over from a failsafe. False, with PX4's STATUSTEXT, when it cannot run now."""
        now = self._t_s
        name = _NAME_OF.get(mode)
        if name is None or mode == MANUAL:
            return False
        if mode == OFFBOARD and not self.offboard.can_enter(now, self._loss_t()):
            self.mode_unavailable("OFFBOARD")
            return False
        if mode == AUTO and self.mission_total == 0:
            self.mode_unavailable("MISSION")
            return False
        self.intended_mode = mode
        self.failsafe = False
        return self._switch(mode)

    def _switch(self, mode: int) -> bool:
        """Fly ``mode`` now (user request or failsafe; the intended mode is not touched)."""
        if mode == OFFBOARD:
            entering = self.mode != OFFBOARD
            self.mode = OFFBOARD
            self._mode_target = None
            self._hold_altitude_m = self._altitude_now()
            if entering:
                self._events.append(Event("mode_change", self._t_s, text=self.mode_name))
            return True
        if mode == AUTO:
            self._finished = None
        return super().set_mode(mode)

    def reboot(self, boot_mode: int) -> None:
        """An in-flight reboot (as :meth:`Autopilot.reboot`: home, mission, cursor and armed
        state kept); the offboard stream and the intended mode are forgotten, and a boot
        mode that cannot run (MISSION without a mission) becomes HOLD."""
        self.offboard.reset()
        self.setpoint = None
        self.intended_mode = None
        self._finished = None
        self._guided = None
        self._speed_override_m_s = None
        self._bank_override = None
        self.failsafe = False
        self.mode = MANUAL  # so that the boot mode is entered
        if not self.set_mode(boot_mode):
            self.set_mode(LOITER)

    def _rtl_target(self, current_alt: float) -> Target:
        """Home, at max(current altitude, home + RTL_RETURN_ALT)."""
        alt = max(current_alt, self.home_altitude_m() + self.params.get("RTL_RETURN_ALT"))
        return Target(self.home.north_m, self.home.east_m, alt)

    def hold_reposition(self, north_m: float, east_m: float, altitude_m: float,
                        radius_m: float | None = None) -> None:  # fmt: skip
        """DO_REPOSITION in HOLD: loiter about this point instead."""
        self._mode_target = Target(north_m, east_m, altitude_m, radius_m, None)

    def change_mission_altitude(self, altitude_m: float) -> None:
        if self.mode == AUTO:
            self.mission.change_altitude(altitude_m)

    def _loss_t(self) -> float:
        return self.params.get("COM_OF_LOSS_T")

    def offboard_setpoint(self, sp: OffboardSetpoint, now_s: float) -> None:
        """A valid offboard setpoint arrived at vehicle time ``now_s``."""
        self.offboard.received(now_s, self._loss_t())
        if sp.altitude_m is None:
            same = self.setpoint is not None and self.setpoint.altitude_m is None
            if not same:
                self._setpoint_hold_alt_m = self._altitude_now()
        self.setpoint = sp

    def _mission_complete(self) -> None:
        """PX4 fixed-wing: the finished mission loiters about its last waypoint in MISSION."""
        if self.mode != AUTO:
            return
        self.mission.done = True
        ned = self._target_ned
        if ned is not None:
            self._finished = Target(ned[0], ned[1], -ned[2])
        else:
            pn, pe = self._pos_ne()
            self._finished = Target(pn, pe, self._altitude_now())
        self._text("Mission finished, loitering")

    # -- failsafe ----------------------------------------------------------------------------

    def offboard_loss_mode(self) -> int:
        """The internal mode COM_OBL_RC_ACT asks for without RC (module docstring)."""
        action = int(self.params.get("COM_OBL_RC_ACT"))
        if action == OBL_RETURN:
            return RTL
        if action == OBL_HOLD:
            return LOITER
        # Position / Altitude / Stabilized need manual control: NAV_RCL_ACT's action instead
        return LOITER if int(self.params.get("NAV_RCL_ACT")) == RCL_HOLD else RTL

    def _check_failsafe(self, now_s: float) -> None:
        if self.intended_mode != OFFBOARD:
            return
        recent = self.offboard.recent(now_s, self._loss_t())
        if self.mode == OFFBOARD and not recent:
            self.failsafe = True
            self._events.append(Event("offboard_loss", now_s, ref_s=self.offboard.last_s))
            self._text("Failsafe activated", _C.MAV_SEVERITY_CRITICAL)
            self._switch(self.offboard_loss_mode())
        elif self.failsafe and recent:
            self.failsafe = False  # the condition cleared: back to the intended mode
            self._switch(OFFBOARD)

    # -- control step ------------------------------------------------------------------------

    def update(self, state) -> NavDemand:
        if self.mode == AUTO and self._finished is not None and self._requested_mode is None:
            self._t_s, self._state = state.t_s, state
            self._check_failsafe(state.t_s)
            if self.mode == AUTO and self._finished is not None:
                demand = self._loiter_demand(self._finished, self.cruise_airspeed_m_s())
                self._update_outputs(state, demand, self._finished)
                return demand
        demand = super().update(state)
        if self.mode == OFFBOARD:
            sp = self.setpoint if self.setpoint is not None else OffboardSetpoint()
            hold = self._setpoint_hold_alt_m if self.setpoint is not None else self._hold_altitude_m
            demand, target = offboard_demand(
                sp,
                airspeed_m_s=self.cruise_airspeed_m_s(),
                hold_altitude_m=hold,
                loiter_radius_m=self.loiter_radius_m(),
                course_now_rad=state.course_rad,
            )
            self._update_outputs(state, demand, target)
        return demand


# ------------------------------------------------------------------ commands


class Px4CommandHandler(CommandHandler):
    """PX4's answers (module docstring): its mode encoding, ACK results, DO_REPOSITION in
    HOLD, the offboard setpoints; the ArduPlane-only GUIDED commands are UNSUPPORTED."""

    ap: Px4Autopilot

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        h = self._command_handlers
        for command in (
            _C.MAV_CMD_GUIDED_CHANGE_SPEED,
            _C.MAV_CMD_GUIDED_CHANGE_ALTITUDE,
            _C.MAV_CMD_GUIDED_CHANGE_HEADING,
            _C.MAV_CMD_NAV_LOITER_UNLIM,
        ):
            h.pop(command, None)
        h[_C.MAV_CMD_DO_SET_MODE] = self._do_set_mode
        h[_C.MAV_CMD_COMPONENT_ARM_DISARM] = self._arm_disarm
        h[_C.MAV_CMD_MISSION_START] = self._mission_start
        h[_C.MAV_CMD_NAV_RETURN_TO_LAUNCH] = self._rtl
        h[_C.MAV_CMD_DO_REPOSITION] = self._do_reposition
        h[_C.MAV_CMD_DO_CHANGE_SPEED] = self._do_change_speed
        self.counters["setpoints"] = 0

    def handle(self, msg, now_s: float, streams=None):
        self.ap.observe_time(now_s)
        kind = msg.get_type()
        if kind in ("SET_POSITION_TARGET_GLOBAL_INT", "SET_POSITION_TARGET_LOCAL_NED"):
            if self._for_us(msg):
                self._setpoint(msg, now_s)
            return []
        if kind == "SET_ATTITUDE_TARGET":  # fixed-wing attitude offboard: not emulated
            self.counters["ignored"] += 1
            return []
        return super().handle(msg, now_s, streams)

    def _setpoint(self, msg, now_s: float) -> None:
        try:
            sp = setpoint_from_message(msg, self.ap.origin, self.ap.home_altitude_m())
        except (ValueError, OverflowError, TypeError):
            self.counters["bad_setpoints"] += 1
            return
        if sp.empty:
            self.counters["bad_setpoints"] += 1
            return
        self.counters["setpoints"] += 1
        self.ap.offboard_setpoint(sp, now_s)

    def _guided_item(self, msg) -> object:
        """MISSION_ITEM(_INT) current=2/3 is ArduPilot's guided goto: PX4 has none."""
        return _C.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), _C.MAV_MISSION_UNSUPPORTED,
            msg.mission_type,
        )  # fmt: skip

    # -- modes -------------------------------------------------------------------------------

    def _px4_mode_result(self, base_mode: float, main: float, sub: float) -> int:
        if not _finite(base_mode, main, sub) or main < 0 or sub < 0:
            return DENIED
        if not int(base_mode) & _C.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return DENIED
        custom = (int(main) & 0xFF) << 16 | (int(sub) & 0xFF) << 24
        name = px4_mode_name(custom)
        internal = FLOWN.get(name)
        if internal is None:
            self.ap.mode_unavailable(name)
            return TEMPORARILY_REJECTED
        return ACCEPTED if self.ap.set_mode(internal) else TEMPORARILY_REJECTED

    def _mode_result(self, base_mode: float, custom_mode: float) -> int:
        """SET_MODE: the packed custom_mode."""
        if not _finite(custom_mode) or custom_mode < 0 or custom_mode != int(custom_mode):
            return DENIED
        mode = px4_mode_from_custom(int(custom_mode))
        return self._px4_mode_result(base_mode, mode.main, mode.sub)

    def _do_set_mode(self, cmd: _Cmd, now_s: float):
        return self._px4_mode_result(cmd.p1, cmd.p2, cmd.p3 if _finite(cmd.p3) else 0.0), []

    def _arm_disarm(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p1):
            return DENIED, []
        force = cmd.p2 if _finite(cmd.p2) else 0.0
        if cmd.p1 == 1.0:
            return (ACCEPTED if self.ap.arm() else TEMPORARILY_REJECTED), []
        if cmd.p1 == 0.0:
            return (ACCEPTED if self.ap.disarm(force) else TEMPORARILY_REJECTED), []
        return DENIED, []

    def _mission_start(self, cmd: _Cmd, now_s: float):
        if self.ap.mission_total == 0:
            self.ap.mode_unavailable("MISSION")
            return DENIED, []
        if _finite(cmd.p1) and cmd.p1 > 0 and not self.ap.set_current(int(cmd.p1)):
            return DENIED, []
        return (ACCEPTED if self.ap.set_mode(AUTO) else TEMPORARILY_REJECTED), []

    def _rtl(self, cmd: _Cmd, now_s: float):
        return (ACCEPTED if self.ap.set_mode(RTL) else TEMPORARILY_REJECTED), []

    def _do_reposition(self, cmd: _Cmd, now_s: float):
        """PX4: with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE switch to HOLD and loiter about the
        point (param3 > 0: radius); without it the point moves only in HOLD (else the command
        is accepted and has no effect, as PX4's navigator ignores it). param4 (yaw) is not
        used by a fixed-wing."""
        if not cmd.is_int and not _finite(cmd.msg.param5, cmd.msg.param6):
            return DENIED, []
        north, east, alt = self._location_ned(cmd.x, cmd.y, cmd.z, cmd.frame)
        flags = int(cmd.p2) if _finite(cmd.p2) else 0
        if flags & _C.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
            if not self.ap.set_mode(LOITER):
                return TEMPORARILY_REJECTED, []
        elif self.ap.mode != LOITER:
            return ACCEPTED, []
        radius = cmd.p3 if _finite(cmd.p3) and cmd.p3 > 0 else None
        self.ap.hold_reposition(north, east, alt, radius)
        return ACCEPTED, []

    def _do_change_speed(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p2) or cmd.p2 <= 0:
            return DENIED, []
        lo, hi = self.params.get("AIRSPEED_MIN"), self.params.get("AIRSPEED_MAX")
        if not lo <= cmd.p2 <= hi:
            return DENIED, []
        self.ap.set_speed_override(float(cmd.p2))
        return ACCEPTED, []


def wire_mission(items: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
    """An ArduPilot-convention mission (seq 0 = home) as PX4 keeps it: home dropped, the
    rest renumbered from 0."""
    return tuple(replace(item, seq=i) for i, item in enumerate(items[1:]))
