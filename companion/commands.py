"""What the companion asks the autopilot for, as values; the one way out is :mod:`companion.encode`.

The setpoint stage (:mod:`companion.setpoints`) returns a :class:`Reposition` or a
:class:`CourseCommand`, the takeover rules (:mod:`companion.takeover`) a :class:`ModeRequest`,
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
class ParamRequest:
    """Ask for the value of the autopilot parameter ``name``."""

    name: str


@dataclass(frozen=True)
class LockstepAck:
    """Lockstep: everything for vehicle time ``time_boot_ms`` has been consumed and sent; a
    lockstep SITL may step on (:mod:`fdm.sim`). A real autopilot ignores it (SYSTEM_TIME with
    no UNIX time)."""

    time_boot_ms: int


Command = Reposition | CourseCommand | ModeRequest | ParamRequest | LockstepAck
