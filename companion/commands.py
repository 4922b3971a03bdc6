"""What the companion asks the autopilot for, as values; the one way out is :mod:`companion.encode`.

The setpoint stage (:mod:`companion.setpoints`) returns a :class:`Reposition` or a
:class:`CourseCommand` (ArduPlane) or a :class:`PositionTarget` (PX4 offboard), the takeover
rules (:mod:`companion.takeover`) a :class:`ModeRequest` (ArduPlane) or :class:`Px4ModeRequest`,
the start-up a :class:`ParamRequest`; the runner hands each to :func:`companion.encode.command`
and sends the message over :class:`companion.link.Link`. Units: degrees for geodetic positions,
metres, radians, m/s². Pure: frozen values, no MAVLink.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Command",
    "CourseCommand",
    "LockstepAck",
    "ModeRequest",
    "ParamRequest",
    "PositionTarget",
    "Px4ModeRequest",
    "Reposition",
]


@dataclass(frozen=True)
class Reposition:
    """Fly to and loiter at (``lat_deg``, ``lon_deg``) at ``alt_m``: above home when
    ``above_home`` (the autopilot's relative altitude), else AMSL. ``loiter_ccw`` loiters
    counter-clockwise there (default clockwise)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    above_home: bool = True
    loiter_ccw: bool = False


@dataclass(frozen=True)
class CourseCommand:
    """Hold ``course_rad`` over ground (clockwise from north), turning with at most
    ``lateral_accel_m_s2``."""

    course_rad: float
    lateral_accel_m_s2: float


@dataclass(frozen=True)
class ModeRequest:
    """Switch the autopilot to ArduPlane mode number ``custom_mode``
    (:data:`mission.conventions.ARDUPLANE_MODES`)."""

    custom_mode: int


@dataclass(frozen=True)
class Px4ModeRequest:
    """Switch a PX4 autopilot to main mode ``main`` (and, in AUTO, sub mode ``sub``)
    (:data:`mission.conventions.PX4_MODES`)."""

    main: int
    sub: int = 0


@dataclass(frozen=True)
class PositionTarget:
    """A PX4 offboard setpoint: the point (``lat_deg``, ``lon_deg``) at ``alt_m`` above home,
    the velocity there (``vn``, ``ve``, ``vd``, m/s, NED) and the acceleration (``an``, ``ae``,
    ``ad``, m/s², NED), stamped with the vehicle time ``time_boot_ms`` it was made for. Yaw and
    yaw rate are not commanded (a fixed-wing flies its course, not a heading)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    vn_m_s: float
    ve_m_s: float
    vd_m_s: float
    an_m_s2: float
    ae_m_s2: float
    ad_m_s2: float
    time_boot_ms: int = 0


@dataclass(frozen=True)
class ParamRequest:
    """Ask for the value of the autopilot parameter ``name``."""

    name: str


@dataclass(frozen=True)
class LockstepAck:
    """Lockstep: everything for vehicle time ``time_boot_ms`` has been consumed and sent; a
    lockstep SITL may step on (:mod:`fdm.sim`). A real autopilot ignores it (SYSTEM_TIME with
    no UNIX time)."""

    time_boot_ms: int


Command = (
    Reposition
    | CourseCommand
    | PositionTarget
    | ModeRequest
    | Px4ModeRequest
    | ParamRequest
    | LockstepAck
)
