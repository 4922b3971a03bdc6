"""MAVLink, ArduPlane and PX4 facts both sides share, each named once.

The companion past its decode edge, the SITL and the mission files all use these names instead
of pymavlink's ``MAV_*`` constants, so a fact (which frames are global, what their altitude is
measured from, which mission items are flown as waypoints, ArduPlane's mode numbers, PX4's
custom-mode encoding, the default acceptance radius) has one definition. Pure: constants and
small conversions.

Altitude frames: GLOBAL / GLOBAL_INT are AMSL; GLOBAL_RELATIVE_ALT(_INT) are above home; the
terrain frames are above the terrain. Neither Swerve side has a terrain database, so terrain
altitudes are taken as above home (flat terrain at home's elevation) — :func:`altitude_amsl_m`
is the one place that rule lives.
"""

from __future__ import annotations

import enum
from typing import NamedTuple

from pymavlink.dialects.v20 import ardupilotmega as _mav

__all__ = [
    "ARDUPLANE_MODES",
    "ARDUPLANE_MODE_NUMBERS",
    "AltitudeReference",
    "CMD_DO_CHANGE_SPEED",
    "CMD_DO_JUMP",
    "CMD_NAV_FENCE_CIRCLE_EXCLUSION",
    "CMD_NAV_FENCE_CIRCLE_INCLUSION",
    "CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION",
    "CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION",
    "CMD_NAV_FENCE_RETURN_POINT",
    "CMD_NAV_LAND",
    "CMD_NAV_LOITER_TIME",
    "CMD_NAV_LOITER_TO_ALT",
    "CMD_NAV_LOITER_TURNS",
    "CMD_NAV_LOITER_UNLIM",
    "CMD_NAV_RALLY_POINT",
    "CMD_NAV_RETURN_TO_LAUNCH",
    "CMD_NAV_SPLINE_WAYPOINT",
    "CMD_NAV_TAKEOFF",
    "CMD_NAV_WAYPOINT",
    "DEFAULT_ACCEPTANCE_RADIUS_M",
    "FRAME_ALTITUDE",
    "FRAME_GLOBAL",
    "FRAME_GLOBAL_INT",
    "FRAME_GLOBAL_RELATIVE_ALT",
    "FRAME_GLOBAL_RELATIVE_ALT_INT",
    "FRAME_GLOBAL_TERRAIN_ALT",
    "FRAME_GLOBAL_TERRAIN_ALT_INT",
    "GLOBAL_FRAMES",
    "MISSION_TYPE_FENCE",
    "MISSION_TYPE_MISSION",
    "MISSION_TYPE_RALLY",
    "WAYPOINT_COMMANDS",
    "AUTOPILOT_ARDUPILOT",
    "AUTOPILOT_PX4",
    "AUTOPILOTS",
    "PX4_COM_OF_LOSS_T_DEFAULT_S",
    "PX4_MODES",
    "Px4Mode",
    "altitude_above_origin_m",
    "altitude_amsl_m",
    "arduplane_mode_name",
    "autopilot_name",
    "px4_custom_mode",
    "px4_mode_from_custom",
    "px4_mode_name",
]

# -- coordinate frames -------------------------------------------------------------------------
FRAME_GLOBAL = _mav.MAV_FRAME_GLOBAL
FRAME_GLOBAL_INT = _mav.MAV_FRAME_GLOBAL_INT
FRAME_GLOBAL_RELATIVE_ALT = _mav.MAV_FRAME_GLOBAL_RELATIVE_ALT
FRAME_GLOBAL_RELATIVE_ALT_INT = _mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
FRAME_GLOBAL_TERRAIN_ALT = _mav.MAV_FRAME_GLOBAL_TERRAIN_ALT
FRAME_GLOBAL_TERRAIN_ALT_INT = _mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT


class AltitudeReference(enum.Enum):
    """What a global frame's altitude is measured from."""

    AMSL = "amsl"
    HOME = "home"
    TERRAIN = "terrain"


#: The global frames (x/y latitude/longitude; degE7 on the wire in the *_INT variants and in
#: MISSION_ITEM_INT) and what each one's altitude is measured from.
FRAME_ALTITUDE: dict[int, AltitudeReference] = {
    FRAME_GLOBAL: AltitudeReference.AMSL,
    FRAME_GLOBAL_INT: AltitudeReference.AMSL,
    FRAME_GLOBAL_RELATIVE_ALT: AltitudeReference.HOME,
    FRAME_GLOBAL_RELATIVE_ALT_INT: AltitudeReference.HOME,
    FRAME_GLOBAL_TERRAIN_ALT: AltitudeReference.TERRAIN,
    FRAME_GLOBAL_TERRAIN_ALT_INT: AltitudeReference.TERRAIN,
}
GLOBAL_FRAMES: frozenset[int] = frozenset(FRAME_ALTITUDE)


def _reference(frame: int) -> AltitudeReference:
    reference = FRAME_ALTITUDE.get(int(frame))
    if reference is None:
        raise ValueError(f"frame {frame} is not a global frame (latitude/longitude/altitude)")
    return reference


def altitude_amsl_m(frame: int, z_m: float, home_alt_amsl_m: float) -> float:
    """Altitude AMSL (m) of a ``z_m`` given in global ``frame`` (terrain taken as home's
    elevation, see the module docstring). Raises ValueError for a frame that is not global."""
    if _reference(frame) is AltitudeReference.AMSL:
        return float(z_m)
    return float(z_m) + float(home_alt_amsl_m)


def altitude_above_origin_m(
    frame: int, z_m: float, *, origin_alt_amsl_m: float, home_above_origin_m: float
) -> float:
    """Altitude (m, up) above a local frame's origin of a ``z_m`` given in global ``frame``,
    for a side that keeps altitudes about an origin (the SITL): AMSL frames are taken from the
    origin's AMSL altitude, home and terrain frames from home's height above the origin (the
    same rule as :func:`altitude_amsl_m`). Raises ValueError for a frame that is not global."""
    if _reference(frame) is AltitudeReference.AMSL:
        return float(z_m) - float(origin_alt_amsl_m)
    return float(home_above_origin_m) + float(z_m)


# -- mission items --------------------------------------------------------------------------------
MISSION_TYPE_MISSION = _mav.MAV_MISSION_TYPE_MISSION
MISSION_TYPE_FENCE = _mav.MAV_MISSION_TYPE_FENCE
MISSION_TYPE_RALLY = _mav.MAV_MISSION_TYPE_RALLY

CMD_NAV_WAYPOINT = _mav.MAV_CMD_NAV_WAYPOINT
CMD_NAV_SPLINE_WAYPOINT = _mav.MAV_CMD_NAV_SPLINE_WAYPOINT
CMD_NAV_LOITER_UNLIM = _mav.MAV_CMD_NAV_LOITER_UNLIM
CMD_NAV_LOITER_TURNS = _mav.MAV_CMD_NAV_LOITER_TURNS
CMD_NAV_LOITER_TIME = _mav.MAV_CMD_NAV_LOITER_TIME
CMD_NAV_RETURN_TO_LAUNCH = _mav.MAV_CMD_NAV_RETURN_TO_LAUNCH
CMD_NAV_LAND = _mav.MAV_CMD_NAV_LAND
CMD_NAV_TAKEOFF = _mav.MAV_CMD_NAV_TAKEOFF
CMD_NAV_LOITER_TO_ALT = _mav.MAV_CMD_NAV_LOITER_TO_ALT
CMD_NAV_FENCE_RETURN_POINT = _mav.MAV_CMD_NAV_FENCE_RETURN_POINT
CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = _mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = _mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CMD_NAV_FENCE_CIRCLE_INCLUSION = _mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
CMD_NAV_FENCE_CIRCLE_EXCLUSION = _mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
CMD_NAV_RALLY_POINT = _mav.MAV_CMD_NAV_RALLY_POINT
CMD_DO_JUMP = _mav.MAV_CMD_DO_JUMP
CMD_DO_CHANGE_SPEED = _mav.MAV_CMD_DO_CHANGE_SPEED

#: Mission items a planner flies through as waypoints, at their positions (the loiters too: the
#: companion passes them; the autopilot in AUTO would circle).
WAYPOINT_COMMANDS: frozenset[int] = frozenset(
    {CMD_NAV_WAYPOINT, CMD_NAV_LOITER_UNLIM, CMD_NAV_LOITER_TURNS, CMD_NAV_LOITER_TIME}
)

#: A waypoint's acceptance radius when neither the item (NAV_WAYPOINT param2) nor the scenario
#: gives one, in metres.
DEFAULT_ACCEPTANCE_RADIUS_M = 50.0

# -- ArduPlane ---------------------------------------------------------------------------------
#: ArduPlane's custom_mode numbers (ArduPlane/mode.h).
ARDUPLANE_MODES: dict[int, str] = {
    0: "MANUAL",
    1: "CIRCLE",
    2: "STABILIZE",
    3: "TRAINING",
    4: "ACRO",
    5: "FBWA",
    6: "FBWB",
    7: "CRUISE",
    8: "AUTOTUNE",
    10: "AUTO",
    11: "RTL",
    12: "LOITER",
    13: "TAKEOFF",
    14: "AVOID_ADSB",
    15: "GUIDED",
}
ARDUPLANE_MODE_NUMBERS: dict[str, int] = {name: num for num, name in ARDUPLANE_MODES.items()}


def arduplane_mode_name(custom_mode: int) -> str:
    """ArduPlane's name for a custom_mode number (``MODE<n>`` when unknown)."""
    return ARDUPLANE_MODES.get(int(custom_mode), f"MODE{int(custom_mode)}")


# -- autopilots --------------------------------------------------------------------------------
#: HEARTBEAT.autopilot values of the two autopilots Swerve speaks to (MAV_AUTOPILOT).
AUTOPILOT_ARDUPILOT = _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
AUTOPILOT_PX4 = _mav.MAV_AUTOPILOT_PX4
#: ``--autopilot`` names -> HEARTBEAT.autopilot.
AUTOPILOTS: dict[str, int] = {"ardupilot": AUTOPILOT_ARDUPILOT, "px4": AUTOPILOT_PX4}


def autopilot_name(heartbeat_autopilot: int) -> str | None:
    """``"ardupilot"`` / ``"px4"`` for a HEARTBEAT.autopilot value, None for any other."""
    for name, value in AUTOPILOTS.items():
        if int(heartbeat_autopilot) == value:
            return name
    return None


# -- PX4 ---------------------------------------------------------------------------------------
# PX4 packs its mode into HEARTBEAT.custom_mode as a main mode in bits 16-23 and, for the AUTO
# main mode, a sub mode in bits 24-31 (px4_custom_mode.h); DO_SET_MODE takes them as param2
# (main) and param3 (sub) with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in param1.
PX4_MAIN_MANUAL = 1
PX4_MAIN_ALTCTL = 2
PX4_MAIN_POSCTL = 3
PX4_MAIN_AUTO = 4
PX4_MAIN_ACRO = 5
PX4_MAIN_OFFBOARD = 6
PX4_MAIN_STABILIZED = 7

PX4_SUB_AUTO_READY = 1
PX4_SUB_AUTO_TAKEOFF = 2
PX4_SUB_AUTO_LOITER = 3
PX4_SUB_AUTO_MISSION = 4
PX4_SUB_AUTO_RTL = 5
PX4_SUB_AUTO_LAND = 6


class Px4Mode(NamedTuple):
    """A PX4 mode as ``(main, sub)``; ``sub`` is 0 outside AUTO."""

    main: int
    sub: int = 0


#: PX4's modes by the names its ground stations show (QGroundControl / MAVSDK).
PX4_MODES: dict[str, Px4Mode] = {
    "MANUAL": Px4Mode(PX4_MAIN_MANUAL),
    "ALTCTL": Px4Mode(PX4_MAIN_ALTCTL),
    "POSCTL": Px4Mode(PX4_MAIN_POSCTL),
    "ACRO": Px4Mode(PX4_MAIN_ACRO),
    "OFFBOARD": Px4Mode(PX4_MAIN_OFFBOARD),
    "STABILIZED": Px4Mode(PX4_MAIN_STABILIZED),
    "READY": Px4Mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_READY),
    "TAKEOFF": Px4Mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_TAKEOFF),
    "HOLD": Px4Mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER),
    "MISSION": Px4Mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION),
    "RTL": Px4Mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_RTL),
    "LAND": Px4Mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND),
}
_PX4_NAMES: dict[Px4Mode, str] = {mode: name for name, mode in PX4_MODES.items()}

#: COM_OF_LOSS_T's default (s): how long PX4 waits without an offboard setpoint before its
#: offboard-loss failsafe (COM_OBL_RC_ACT) engages.
PX4_COM_OF_LOSS_T_DEFAULT_S = 1.0


def px4_custom_mode(mode: Px4Mode) -> int:
    """HEARTBEAT.custom_mode for a PX4 mode."""
    return (int(mode.main) & 0xFF) << 16 | (int(mode.sub) & 0xFF) << 24


def px4_mode_from_custom(custom_mode: int) -> Px4Mode:
    """The PX4 mode packed in a HEARTBEAT.custom_mode (sub mode kept only in AUTO)."""
    main = (int(custom_mode) >> 16) & 0xFF
    sub = (int(custom_mode) >> 24) & 0xFF
    return Px4Mode(main, sub if main == PX4_MAIN_AUTO else 0)


def px4_mode_name(custom_mode: int) -> str:
    """PX4's name for a HEARTBEAT.custom_mode (``PX4:<main>.<sub>`` when unknown)."""
    mode = px4_mode_from_custom(custom_mode)
    return _PX4_NAMES.get(mode, f"PX4:{mode.main}.{mode.sub}")
