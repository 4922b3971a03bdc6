"""MAVLink and ArduPlane facts both sides share, each named once.

The companion past its decode edge, the SITL and the mission files all use these names instead
of pymavlink's ``MAV_*`` constants, so a fact (which frames are global, what their altitude is
measured from, which mission items are flown as waypoints, ArduPlane's mode numbers, the
default acceptance radius) has one definition. Pure: constants and one conversion.

Altitude frames: GLOBAL / GLOBAL_INT are AMSL; GLOBAL_RELATIVE_ALT(_INT) are above home; the
terrain frames are above the terrain. Neither Swerve side has a terrain database, so terrain
altitudes are taken as above home (flat terrain at home's elevation) — :func:`altitude_amsl_m`
is the one place that rule lives.
"""

from __future__ import annotations

import enum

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
    "altitude_above_origin_m",
    "altitude_amsl_m",
    "arduplane_mode_name",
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
