"""Typed commands -> MAVLink messages: the companion's one encode boundary for MAVLink units.

Inputs: SI values (degrees for geodetic positions, metres, radians). Outputs: pymavlink message
objects (``pymavlink.dialects.v20.ardupilotmega``), not yet packed; the link packs and sends
them with the companion's own sysid/compid. Pure: no I/O, no time, no state.

What ArduPlane does with them (checked against ArduPlane/GCS_Mavlink.cpp):

- ``COMMAND_INT MAV_CMD_DO_REPOSITION``: x/y = lat/lon degE7, z = altitude in ``frame``
  (GLOBAL_RELATIVE_ALT_INT = above home, GLOBAL_INT = AMSL); param4 = 0 loiters clockwise,
  non-zero counter-clockwise; param2 bit 0 (MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) would switch
  the vehicle to GUIDED. **We never set that bit when streaming setpoints**: if a pilot leaves
  GUIDED, a setpoint already in flight must not drag the aircraft back. Outside GUIDED Plane
  answers MAV_RESULT_FAILED. In GUIDED it sets the guided waypoint (prev = current location),
  flies to it and loiters there at WP_LOITER_RAD indefinitely.
- ``COMMAND_INT MAV_CMD_GUIDED_CHANGE_HEADING``: only in GUIDED (else FAILED); param1 0 =
  course over ground (1 = heading), param2 degrees in [0, 360) (else DENIED), param3 a lateral
  acceleration limit in m/s/s (Plane derives a bank limit atan(a/g) from it; at least 0.05).
  It has no timeout: the aircraft holds the course until told otherwise.
- ``COMMAND_LONG MAV_CMD_DO_SET_MODE``: param1 MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 the
  ArduPlane custom mode number.
- ``COMMAND_LONG MAV_CMD_SET_MESSAGE_INTERVAL`` (param1 message id, param2 interval µs) and
  ``MAV_CMD_REQUEST_MESSAGE`` (param1 message id).
- ``PARAM_REQUEST_READ`` by name (param_index -1).

What PX4 does with the PX4 ones (checked against PX4's mavlink_receiver.cpp and
fw_pos_control; the companion's setpoint docstring, :mod:`companion.setpoints`, has the
fixed-wing meaning):

- ``SET_POSITION_TARGET_GLOBAL_INT``, coordinate_frame GLOBAL_RELATIVE_ALT_INT (alt above
  home), lat/lon degE7, vx/vy/vz m/s NED, afx/afy/afz m/s² NED, type_mask
  POSITION_TARGET_TYPEMASK with yaw (1024) and yaw rate (2048) ignored and nothing else: every
  position, velocity and acceleration field is used. Obeyed only in OFFBOARD, but it is also
  PX4's proof of life for the offboard link: PX4 switches into OFFBOARD only after it has
  arrived for a while, and falls back to its offboard-loss failsafe when it stops.
- ``COMMAND_LONG MAV_CMD_DO_SET_MODE`` for PX4: param1 MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
  param2 the main mode, param3 the sub mode (AUTO's), as PX4's commander reads them.

:func:`command` is the way out for the companion's command values (:mod:`companion.commands`):
the stages past the edge return values, the runner encodes them here and the link sends them.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.commands import (
    Command,
    CourseCommand,
    LockstepAck,
    ModeRequest,
    ParamRequest,
    PositionTarget,
    Px4ModeRequest,
    Reposition,
)

__all__ = [
    "change_heading",
    "command",
    "heartbeat",
    "param_request_read",
    "position_target_global_int",
    "reposition",
    "request_message",
    "set_message_interval",
    "set_mode",
    "set_mode_px4",
    "OFFBOARD_TYPE_MASK",
]

#: SET_POSITION_TARGET_GLOBAL_INT.type_mask: use position, velocity and acceleration; ignore
#: yaw and yaw rate.
OFFBOARD_TYPE_MASK = (
    mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def heartbeat() -> mavlink.MAVLink_heartbeat_message:
    """The companion's HEARTBEAT: MAV_TYPE_ONBOARD_CONTROLLER, no autopilot, active."""
    return mavlink.MAVLink_heartbeat_message(
        type=mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot=mavlink.MAV_AUTOPILOT_INVALID,
        base_mode=0,
        custom_mode=0,
        system_status=mavlink.MAV_STATE_ACTIVE,
        mavlink_version=3,
    )


def reposition(
    target_system: int,
    target_component: int,
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    *,
    frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    loiter_ccw: bool = False,
) -> mavlink.MAVLink_command_int_message:
    """A GUIDED reposition ("fly to and loiter at") to (lat_deg, lon_deg, alt_m in ``frame``).

    Never sets the change-mode flag (see the module docstring). Raises ValueError on NaN or
    out-of-range coordinates.
    """
    lat = _finite("lat_deg", lat_deg)
    lon = _finite("lon_deg", lon_deg)
    alt = _finite("alt_m", alt_m)
    if not -90.0 <= lat <= 90.0:
        raise ValueError(f"lat_deg must be in [-90, 90], got {lat}")
    if not -180.0 <= lon <= 180.0:
        raise ValueError(f"lon_deg must be in [-180, 180], got {lon}")
    if frame not in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_FRAME_GLOBAL_INT):
        raise ValueError(f"frame must be GLOBAL_RELATIVE_ALT_INT or GLOBAL_INT, got {frame}")
    return mavlink.MAVLink_command_int_message(
        target_system=target_system,
        target_component=target_component,
        frame=frame,
        command=mavlink.MAV_CMD_DO_REPOSITION,
        current=0,
        autocontinue=0,
        param1=-1.0,  # ground speed: default
        param2=0.0,  # flags: no MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, ever
        param3=0.0,
        param4=1.0 if loiter_ccw else 0.0,
        x=int(round(lat * 1e7)),
        y=int(round(lon * 1e7)),
        z=alt,
    )


def change_heading(
    target_system: int,
    target_component: int,
    course_rad: float,
    lateral_accel_m_s2: float,
) -> mavlink.MAVLink_command_int_message:
    """GUIDED_CHANGE_HEADING: hold ``course_rad`` (over ground, clockwise from north).

    ``lateral_accel_m_s2`` is the turn's lateral acceleration limit (v² κmax for the aircraft's
    minimum turn radius); Plane takes at least 0.05.
    """
    course = _finite("course_rad", course_rad)
    accel = _finite("lateral_accel_m_s2", lateral_accel_m_s2)
    if accel <= 0.0:
        raise ValueError(f"lateral_accel_m_s2 must be > 0, got {accel}")
    deg = math.degrees(course) % 360.0
    if deg >= 360.0:  # float rounding of a tiny negative angle
        deg = 0.0
    return mavlink.MAVLink_command_int_message(
        target_system=target_system,
        target_component=target_component,
        frame=mavlink.MAV_FRAME_GLOBAL,
        command=mavlink.MAV_CMD_GUIDED_CHANGE_HEADING,
        current=0,
        autocontinue=0,
        param1=0.0,  # HEADING_TYPE_COURSE_OVER_GROUND
        param2=deg,
        param3=accel,
        param4=0.0,
        x=0,
        y=0,
        z=0.0,
    )


def _command_long(target_system, target_component, command, *params):
    p = list(params) + [0.0] * (7 - len(params))
    return mavlink.MAVLink_command_long_message(
        target_system, target_component, command, 0, *(float(v) for v in p)
    )


def set_mode(
    target_system: int, target_component: int, custom_mode: int
) -> mavlink.MAVLink_command_long_message:
    """DO_SET_MODE to an ArduPlane custom mode number."""
    if not 0 <= int(custom_mode) < 256:
        raise ValueError(f"custom_mode must be in [0, 255], got {custom_mode}")
    return _command_long(
        target_system,
        target_component,
        mavlink.MAV_CMD_DO_SET_MODE,
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        int(custom_mode),
    )


def set_mode_px4(
    target_system: int, target_component: int, main: int, sub: int = 0
) -> mavlink.MAVLink_command_long_message:
    """DO_SET_MODE to a PX4 mode: param2 the main mode, param3 the sub mode."""
    for name, value in (("main", main), ("sub", sub)):
        if not 0 <= int(value) < 256:
            raise ValueError(f"PX4 {name} mode must be in [0, 255], got {value}")
    return _command_long(
        target_system,
        target_component,
        mavlink.MAV_CMD_DO_SET_MODE,
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        int(main),
        int(sub),
    )


def position_target_global_int(
    target_system: int, target_component: int, target: PositionTarget
) -> mavlink.MAVLink_set_position_target_global_int_message:
    """SET_POSITION_TARGET_GLOBAL_INT for a PX4 offboard setpoint (module docstring): altitude
    above home, position + velocity + acceleration used, yaw and yaw rate ignored. Raises
    ValueError on a non-finite value or an out-of-range position."""
    lat = _finite("lat_deg", target.lat_deg)
    lon = _finite("lon_deg", target.lon_deg)
    if not -90.0 <= lat <= 90.0:
        raise ValueError(f"lat_deg must be in [-90, 90], got {lat}")
    if not -180.0 <= lon <= 180.0:
        raise ValueError(f"lon_deg must be in [-180, 180], got {lon}")
    values = {
        name: _finite(name, getattr(target, name))
        for name in ("alt_m", "vn_m_s", "ve_m_s", "vd_m_s", "an_m_s2", "ae_m_s2", "ad_m_s2")
    }
    return mavlink.MAVLink_set_position_target_global_int_message(
        time_boot_ms=int(target.time_boot_ms) & 0xFFFFFFFF,
        target_system=target_system,
        target_component=target_component,
        coordinate_frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        type_mask=OFFBOARD_TYPE_MASK,
        lat_int=int(round(lat * 1e7)),
        lon_int=int(round(lon * 1e7)),
        alt=values["alt_m"],
        vx=values["vn_m_s"],
        vy=values["ve_m_s"],
        vz=values["vd_m_s"],
        afx=values["an_m_s2"],
        afy=values["ae_m_s2"],
        afz=values["ad_m_s2"],
        yaw=0.0,
        yaw_rate=0.0,
    )


def set_message_interval(
    target_system: int, target_component: int, message_id: int, rate_hz: float
) -> mavlink.MAVLink_command_long_message:
    """SET_MESSAGE_INTERVAL for ``message_id`` at ``rate_hz`` (> 0)."""
    rate = _finite("rate_hz", rate_hz)
    if rate <= 0.0:
        raise ValueError(f"rate_hz must be > 0, got {rate}")
    return _command_long(
        target_system,
        target_component,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
        int(message_id),
        round(1e6 / rate),
    )


def request_message(
    target_system: int, target_component: int, message_id: int
) -> mavlink.MAVLink_command_long_message:
    """REQUEST_MESSAGE: ask for one ``message_id`` (e.g. HOME_POSITION) now."""
    return _command_long(
        target_system, target_component, mavlink.MAV_CMD_REQUEST_MESSAGE, int(message_id)
    )


def param_request_read(
    target_system: int, target_component: int, name: str
) -> mavlink.MAVLink_param_request_read_message:
    """PARAM_REQUEST_READ of the parameter ``name`` (by name: param_index -1)."""
    return mavlink.MAVLink_param_request_read_message(
        target_system, target_component, name.encode(), -1
    )


def lockstep_ack(time_boot_ms: int):
    """SYSTEM_TIME with ``time_unix_usec`` 0 (no UNIX time: ArduPilot's RTC rejects it) and
    the consumed vehicle time: the lockstep acknowledgement (:mod:`fdm.sim`)."""
    return mavlink.MAVLink_system_time_message(0, int(time_boot_ms) & 0xFFFFFFFF)


def command(value: Command, target_system: int, target_component: int):
    """The MAVLink message for one of the companion's command values, addressed to the
    vehicle (``target_system``, ``target_component``). TypeError for anything else."""
    ts, tc = target_system, target_component
    if isinstance(value, Reposition):
        frame = (
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            if value.above_home
            else mavlink.MAV_FRAME_GLOBAL_INT
        )
        return reposition(
            ts,
            tc,
            value.lat_deg,
            value.lon_deg,
            value.alt_m,
            frame=frame,
            loiter_ccw=value.loiter_ccw,
        )
    if isinstance(value, CourseCommand):
        return change_heading(ts, tc, value.course_rad, value.lateral_accel_m_s2)
    if isinstance(value, PositionTarget):
        return position_target_global_int(ts, tc, value)
    if isinstance(value, ModeRequest):
        return set_mode(ts, tc, value.custom_mode)
    if isinstance(value, Px4ModeRequest):
        return set_mode_px4(ts, tc, value.main, value.sub)
    if isinstance(value, ParamRequest):
        return param_request_read(ts, tc, value.name)
    if isinstance(value, LockstepAck):
        return lockstep_ack(value.time_boot_ms)
    raise TypeError(f"not a companion command: {value!r}")
