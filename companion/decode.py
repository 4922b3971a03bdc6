"""MAVLink -> typed values: the companion's one decode edge (past it, no pymavlink, no MAV_*).

Inputs: pymavlink messages (``pymavlink.dialects.v20.ardupilotmega``) from the autopilot, as
:class:`companion.link.Link` accepted them. Outputs: frozen values in SI units and radians, one
type per thing the companion uses —

- :class:`VehicleState` (ownship, local NED about the origin) from GLOBAL_POSITION_INT with the
  latest ATTITUDE and VFR_HUD (:class:`StateAssembler`);
- :class:`VehicleMode` (mode number and name, armed, which autopilot) from an autopilot's
  HEARTBEAT: ArduPlane's mode numbers, or PX4's main/sub custom modes when the HEARTBEAT's
  ``autopilot`` field says PX4 (:func:`mission.conventions.px4_mode_name`);
- :class:`Home` from HOME_POSITION;
- :class:`TrafficReport` (one ADSB_VEHICLE, geodetic, its validity flags as booleans);
- :class:`CommandAck` (COMMAND_ACK: refused? answering a setpoint?);
- :class:`ParamValue` (PARAM_VALUE), :class:`StatusText` (STATUSTEXT);
- :class:`MissionMessage` (MISSION_COUNT / MISSION_ITEM_INT / MISSION_REQUEST(_INT) /
  MISSION_ACK / MISSION_CURRENT / MISSION_ITEM_REACHED: kind, mission type, seq, count, result);
- :class:`VehicleTimeReset` when GLOBAL_POSITION_INT's time_boot_ms went backwards by more than
  1 s (an autopilot reboot), just before that message's state.

:class:`Decoder` is the stateful front: ``decode(msg)`` gives the values one message yields
(usually one, none for ATTITUDE/VFR_HUD, which only refresh the state). Every message it is
given is counted exactly once, by type, in one of three counters: ``accepted`` (it yielded a
value or refreshed the state), ``counters`` (no value: a type the companion does not use, or a
HEARTBEAT that is not our autopilot's) or ``rejected`` (keyed ``TYPE.reason``: its content is
unusable and it changed nothing). Rejected are: GLOBAL_POSITION_INT and HOME_POSITION with
|lat| > 90°, |lon| > 180° or an altitude outside [-1 km, 50 km] (``out_of_range``: a home there
would become the local origin); ATTITUDE and VFR_HUD with a non-finite number (``nan``: the
previous attitude and airspeed are kept). ADSB_VEHICLE is judged by the tracker
(:mod:`companion.tracker`). Values that happen at a moment carry the vehicle time
(``time_s``: the latest time_boot_ms seen, None before any).

MAVLink units converted here and nowhere else: degE7 -> deg, mm -> m, cdeg -> rad, cm/s -> m/s,
ms -> s. Frames: the local frame is NED (north_m, east_m, down_m) about the **origin**; the
origin is the vehicle's HOME_POSITION, unless a scenario origin is given (``swerve fly
--scenario``), in which case that fixed origin is used so the companion's NED matches the
scenario's and the SITL truth log's. The state says which (``origin_source``).

Vehicle time: ``time_s`` is the autopilot's ``time_boot_ms`` / 1000, so every rate loop runs
on vehicle time (the same flight gives the same decisions at any SITL speedup).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.state import VehicleState
from mission.conventions import (
    ARDUPLANE_MODE_NUMBERS,
    AUTOPILOT_PX4,
    PX4_MODES,
    arduplane_mode_name,
    autopilot_name,
    px4_mode_from_custom,
    px4_mode_name,
)
from mission.frames import GeoOrigin, geodetic_to_ned

__all__ = [
    "CommandAck",
    "Decoded",
    "Decoder",
    "Home",
    "MissionMessage",
    "ParamValue",
    "StateAssembler",
    "StatusText",
    "TrafficReport",
    "VehicleMode",
    "VehicleState",
    "VehicleTimeReset",
    "decode_heartbeat",
    "decode_home",
    "decode_param_value",
    "decode_traffic",
    "is_autopilot_heartbeat",
]

_NON_AUTOPILOT_TYPES = frozenset(
    {
        mavlink.MAV_TYPE_GCS,
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        mavlink.MAV_TYPE_GIMBAL,
        mavlink.MAV_TYPE_ADSB,
        mavlink.MAV_TYPE_CAMERA,
    }
)


@dataclass(frozen=True)
class VehicleMode:
    """The autopilot's mode and arming state from one HEARTBEAT. ``custom_mode`` is the
    HEARTBEAT's (ArduPlane's mode number; PX4's packed main/sub mode); ``autopilot`` is
    ``"ardupilot"``, ``"px4"`` or None (another autopilot, read as ArduPlane)."""

    custom_mode: int
    name: str
    armed: bool
    system_status: int
    time_s: float | None = None
    autopilot: str | None = "ardupilot"

    @property
    def is_guided(self) -> bool:
        """ArduPlane's GUIDED."""
        return self.autopilot != "px4" and self.custom_mode == ARDUPLANE_MODE_NUMBERS["GUIDED"]

    @property
    def is_offboard(self) -> bool:
        """PX4's OFFBOARD."""
        return (
            self.autopilot == "px4"
            and px4_mode_from_custom(self.custom_mode) == PX4_MODES["OFFBOARD"]
        )

    @property
    def in_failsafe(self) -> bool:
        """PX4 reports a failsafe in progress as system_status MAV_STATE_CRITICAL."""
        return self.autopilot == "px4" and self.system_status == mavlink.MAV_STATE_CRITICAL

    @property
    def is_command_mode(self) -> bool:
        """The mode the companion commands in: GUIDED on ArduPlane, OFFBOARD on PX4."""
        return self.is_offboard if self.autopilot == "px4" else self.is_guided


@dataclass(frozen=True)
class Home:
    """HOME_POSITION, geodetic (alt AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float

    def origin(self) -> GeoOrigin:
        return GeoOrigin(self.lat_deg, self.lon_deg, self.alt_amsl_m)


def _flag(bit: int) -> property:
    """A read-only bool property: is ``bit`` set in the value's ``flags``."""
    return property(lambda self: bool(self.flags & bit))


@dataclass(frozen=True)
class TrafficReport:
    """One ADSB_VEHICLE in SI units; validity is in ``flags`` (ADSB_FLAGS_*, read through the
    ``*_valid`` properties), not checked here.

    ``time_s`` is the vehicle time at which the report was received (the latest time_boot_ms
    seen; None before any); ``origin`` the local origin known then (None before one is known),
    so the report can be placed in the frame that was current when it arrived.
    ``heading_rad`` is the course over ground clockwise from north; ``hor_speed_m_s``
    the horizontal ground speed; ``ver_speed_up_m_s`` the vertical speed, positive up
    (MAVLink's convention for ADSB_VEHICLE). ``tslc_s`` time since last communication.
    ``src_system`` / ``src_component``: the MAVLink header of the message that carried it
    (None when not known), so the tracker can tell two senders of one ICAO address apart.
    """

    time_s: float
    icao: int
    callsign: str
    lat_deg: float
    lon_deg: float
    altitude_type: int
    alt_m: float
    heading_rad: float
    hor_speed_m_s: float
    ver_speed_up_m_s: float
    flags: int
    tslc_s: float
    emitter_type: int
    squawk: int
    origin: GeoOrigin | None = None
    src_system: int | None = None
    src_component: int | None = None

    @property
    def source(self) -> tuple[int | None, int | None]:
        """(system, component) of the sender."""
        return (self.src_system, self.src_component)

    coords_valid = _flag(mavlink.ADSB_FLAGS_VALID_COORDS)
    altitude_valid = _flag(mavlink.ADSB_FLAGS_VALID_ALTITUDE)
    heading_valid = _flag(mavlink.ADSB_FLAGS_VALID_HEADING)
    velocity_valid = _flag(mavlink.ADSB_FLAGS_VALID_VELOCITY)
    vertical_velocity_valid = _flag(mavlink.ADSB_FLAGS_VERTICAL_VELOCITY_VALID)


_SETPOINT_COMMANDS = frozenset(
    {mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_CMD_GUIDED_CHANGE_HEADING}
)


@dataclass(frozen=True)
class CommandAck:
    """COMMAND_ACK: the command number and the result number, at vehicle time ``time_s``."""

    command: int
    result: int
    time_s: float | None = None

    @property
    def refused(self) -> bool:
        """MAV_RESULT_FAILED: what ArduPlane answers a guided command outside GUIDED."""
        return self.result == mavlink.MAV_RESULT_FAILED

    @property
    def answers_setpoint(self) -> bool:
        """The ack is for a guided setpoint (DO_REPOSITION or GUIDED_CHANGE_HEADING)."""
        return self.command in _SETPOINT_COMMANDS


@dataclass(frozen=True)
class ParamValue:
    """PARAM_VALUE: parameter ``name`` is ``value``."""

    name: str
    value: float


@dataclass(frozen=True)
class StatusText:
    """STATUSTEXT: ``severity`` (0 emergency .. 7 debug) and the text."""

    severity: int
    text: str


@dataclass(frozen=True)
class MissionMessage:
    """A mission-protocol message from the vehicle (the transfer itself runs in the edge,
    :func:`companion.link.download`): its kind (the message name), mission type, and the seq /
    count / result it carries (None where the message has none)."""

    kind: str
    mission_type: int | None = None
    seq: int | None = None
    count: int | None = None
    result: int | None = None


@dataclass(frozen=True)
class VehicleTimeReset:
    """Vehicle time went backwards from ``previous_s`` to ``time_s``: the autopilot rebooted."""

    time_s: float
    previous_s: float


def is_autopilot_heartbeat(msg, target_system: int | None = None) -> bool:
    """True when ``msg`` is a HEARTBEAT from an autopilot (not a GCS, companion, gimbal...)."""
    if msg.get_type() != "HEARTBEAT":
        return False
    if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID or msg.type in _NON_AUTOPILOT_TYPES:
        return False
    return target_system is None or msg.get_srcSystem() == target_system


def decode_heartbeat(msg, time_s: float | None = None) -> VehicleMode:
    """HEARTBEAT -> :class:`VehicleMode`: PX4's custom modes when ``msg.autopilot`` is
    MAV_AUTOPILOT_PX4, ArduPlane's otherwise."""
    armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    px4 = int(msg.autopilot) == AUTOPILOT_PX4
    return VehicleMode(
        custom_mode=int(msg.custom_mode),
        name=px4_mode_name(msg.custom_mode) if px4 else arduplane_mode_name(msg.custom_mode),
        armed=armed,
        system_status=int(msg.system_status),
        time_s=time_s,
        autopilot=autopilot_name(int(msg.autopilot)),
    )


def decode_home(msg) -> Home:
    """HOME_POSITION -> :class:`Home` (latitude/longitude degE7, altitude mm AMSL)."""
    return Home(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)


def _text(raw) -> str:
    """A fixed-length MAVLink char field as text (up to the first NUL)."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0]


def decode_traffic(msg, time_s: float | None, origin: GeoOrigin | None = None) -> TrafficReport:
    """ADSB_VEHICLE -> :class:`TrafficReport` (degE7, mm, cdeg, cm/s -> deg, m, rad, m/s)."""
    return TrafficReport(
        time_s=None if time_s is None else float(time_s),
        icao=int(msg.ICAO_address),
        callsign=_text(msg.callsign).strip(),
        lat_deg=msg.lat * 1e-7,
        lon_deg=msg.lon * 1e-7,
        altitude_type=int(msg.altitude_type),
        alt_m=msg.altitude * 1e-3,
        heading_rad=math.radians(msg.heading * 1e-2),
        hor_speed_m_s=msg.hor_velocity * 1e-2,
        ver_speed_up_m_s=msg.ver_velocity * 1e-2,
        flags=int(msg.flags),
        tslc_s=float(msg.tslc),
        emitter_type=int(msg.emitter_type),
        squawk=int(msg.squawk),
        origin=origin,
        src_system=int(msg.get_srcSystem()),
        src_component=int(msg.get_srcComponent()),
    )


class StateAssembler:
    """Builds :class:`VehicleState` from GLOBAL_POSITION_INT + the latest ATTITUDE / VFR_HUD.

    ``origin``: a fixed origin (the scenario's) or None to take it from HOME_POSITION. Until an
    origin is known, :meth:`update` returns None for GLOBAL_POSITION_INT. ``time_s`` is the
    latest vehicle time seen (time_boot_ms of GLOBAL_POSITION_INT or ATTITUDE), None before any.
    """

    def __init__(self, origin: GeoOrigin | None = None) -> None:
        self._fixed_origin = origin
        self.home: Home | None = None
        self._home_origin: tuple[Home, GeoOrigin] | None = None
        self.time_s: float | None = None
        self._attitude = (math.nan, math.nan, math.nan)
        self._airspeed_m_s = math.nan

    @property
    def origin(self) -> GeoOrigin | None:
        if self._fixed_origin is not None:
            return self._fixed_origin
        home = self.home
        if home is None:
            return None
        if self._home_origin is None or self._home_origin[0] is not home:
            self._home_origin = (home, home.origin())  # built once per home, not per message
        return self._home_origin[1]

    @property
    def origin_source(self) -> str:
        return "scenario" if self._fixed_origin is not None else "home"

    def reoriented(self, origin: GeoOrigin) -> StateAssembler:
        """A new assembler with the fixed ``origin`` that knows what this one knows (home,
        vehicle time, the latest attitude and airspeed)."""
        other = StateAssembler(origin)
        other.home = self.home
        other.time_s = self.time_s
        other._attitude = self._attitude
        other._airspeed_m_s = self._airspeed_m_s
        return other

    def reset_time(self) -> None:
        """Forget vehicle time (after a vehicle reboot: time_boot_ms went backwards)."""
        self.time_s = None

    def update(self, msg) -> VehicleState | Home | None:
        """Feed one message; returns a new VehicleState (or Home) when one is complete."""
        kind = msg.get_type()
        if kind == "ATTITUDE":
            self._attitude = (float(msg.roll), float(msg.pitch), float(msg.yaw))
            self.time_s = msg.time_boot_ms * 1e-3
        elif kind == "VFR_HUD":
            self._airspeed_m_s = float(msg.airspeed)
        elif kind == "HOME_POSITION":
            self.home = decode_home(msg)
            return self.home
        elif kind == "GLOBAL_POSITION_INT":
            self.time_s = msg.time_boot_ms * 1e-3
            origin = self.origin
            if origin is None:
                return None
            lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3
            n, e, d = geodetic_to_ned(lat, lon, alt, origin)
            vn, ve, vd = msg.vx * 1e-2, msg.vy * 1e-2, msg.vz * 1e-2
            roll, pitch, yaw = self._attitude
            if math.isnan(yaw) and msg.hdg != 65535:
                yaw = math.radians(msg.hdg * 1e-2)
            return VehicleState(
                time_s=self.time_s,
                north_m=float(n),
                east_m=float(e),
                down_m=float(d),
                vn_m_s=vn,
                ve_m_s=ve,
                vd_m_s=vd,
                roll_rad=roll,
                pitch_rad=pitch,
                yaw_rad=yaw,
                airspeed_m_s=self._airspeed_m_s,
                lat_deg=lat,
                lon_deg=lon,
                alt_amsl_m=alt,
                relative_alt_m=msg.relative_alt * 1e-3,
                origin=origin,
                origin_source=self.origin_source,
            )
        return None


_INT_PARAM_TYPES = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B",
    mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I",
    mavlink.MAV_PARAM_TYPE_INT32: "<i",
}


def decode_param_value(msg, bytewise: bool = False) -> ParamValue:
    """PARAM_VALUE -> :class:`ParamValue`. ``bytewise``: integer parameters travel as the
    integer's bytes in the float field (PX4's MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE),
    not as the float of the integer (ArduPilot's)."""
    import struct

    value = float(msg.param_value)
    fmt = _INT_PARAM_TYPES.get(int(msg.param_type)) if bytewise else None
    if fmt is not None:
        raw = struct.pack("<f", value)[: struct.calcsize(fmt)]
        value = float(struct.unpack(fmt, raw)[0])
    return ParamValue(_text(msg.param_id), value)


def _mission_message(msg) -> MissionMessage:
    def field(name):
        value = getattr(msg, name, None)
        return None if value is None else int(value)

    return MissionMessage(
        msg.get_type(),
        field("mission_type"),
        field("seq"),
        field("count"),
        field("type") if msg.get_type() == "MISSION_ACK" else None,
    )


_MISSION_KINDS = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST",
        "MISSION_REQUEST_INT",
        "MISSION_ACK",
        "MISSION_CURRENT",
        "MISSION_ITEM_REACHED",
    }
)

Decoded = (
    VehicleState
    | VehicleMode
    | Home
    | TrafficReport
    | CommandAck
    | ParamValue
    | StatusText
    | MissionMessage
    | VehicleTimeReset
)


def _geodetic_ok(lat_deg: float, lon_deg: float, alt_m: float) -> bool:
    return abs(lat_deg) <= 90.0 and abs(lon_deg) <= 180.0 and -1000.0 <= alt_m <= 50000.0


def _rejection(msg) -> str | None:
    """Why ``msg`` (of a type the decoder uses) is unusable, or None."""
    kind = msg.get_type()
    if kind == "GLOBAL_POSITION_INT":
        ok = _geodetic_ok(msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
    elif kind == "HOME_POSITION":
        ok = _geodetic_ok(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)
    elif kind == "ATTITUDE":
        ok = all(math.isfinite(float(v)) for v in (msg.roll, msg.pitch, msg.yaw))
        return None if ok else "nan"
    elif kind == "VFR_HUD":
        return None if math.isfinite(float(msg.airspeed)) else "nan"
    else:
        return None
    return None if ok else "out_of_range"


class Decoder:
    """One autopilot's messages -> typed values (see the module docstring).

    ``target_system``: the autopilot's system id (HEARTBEATs from other systems or from
    non-autopilots yield no :class:`VehicleMode`). ``assembler``: the state assembler (its origin
    rule: fixed, or from HOME_POSITION). ``accepted`` (by type), ``counters`` (no value, by
    type) and ``rejected`` (by ``TYPE.reason``): every message decoded, counted once.
    """

    def __init__(self, target_system: int | None, assembler: StateAssembler) -> None:
        self.target_system = target_system
        self.assembler = assembler
        self.accepted: Counter[str] = Counter()
        self.counters: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()

    @property
    def origin(self) -> GeoOrigin | None:
        return self.assembler.origin

    @property
    def home(self) -> Home | None:
        return self.assembler.home

    @property
    def time_s(self) -> float | None:
        return self.assembler.time_s

    def reoriented(self, origin: GeoOrigin) -> Decoder:
        """A decoder for the same vehicle with the fixed ``origin`` (a flight plan that has its
        own), keeping what this one knows (home, vehicle time, latest attitude and airspeed)."""
        return Decoder(self.target_system, self.assembler.reoriented(origin))

    def decode(self, msg) -> tuple[Decoded, ...]:
        """The values ``msg`` yields, in order (counted: see the class docstring)."""
        kind = msg.get_type()
        reason = _rejection(msg)
        if reason is not None:
            self.rejected[f"{kind}.{reason}"] += 1
            return ()
        values = self._decode(kind, msg)
        if values is None:
            self.counters[kind] += 1
            return ()
        self.accepted[kind] += 1
        return values

    def _decode(self, kind: str, msg) -> tuple[Decoded, ...] | None:
        """The values of a usable message; None when it has none for the companion."""
        sa = self.assembler
        if kind == "HEARTBEAT":
            if is_autopilot_heartbeat(msg, self.target_system):
                return (decode_heartbeat(msg, sa.time_s),)
        elif kind == "GLOBAL_POSITION_INT":
            previous = sa.time_s
            out = ()
            if previous is not None and msg.time_boot_ms * 1e-3 < previous - 1.0:
                sa.reset_time()
                out = (VehicleTimeReset(msg.time_boot_ms * 1e-3, previous),)
            state = sa.update(msg)
            return out + ((state,) if state is not None else ())
        elif kind in ("ATTITUDE", "VFR_HUD", "HOME_POSITION"):
            value = sa.update(msg)
            return (value,) if value is not None else ()
        elif kind == "ADSB_VEHICLE":
            return (decode_traffic(msg, sa.time_s, sa.origin),)
        elif kind == "COMMAND_ACK":
            return (CommandAck(int(msg.command), int(msg.result), sa.time_s),)
        elif kind == "PARAM_VALUE":
            return (decode_param_value(msg),)
        elif kind == "STATUSTEXT":
            return (StatusText(int(msg.severity), _text(msg.text)),)
        elif kind in _MISSION_KINDS:
            return (_mission_message(msg),)
        return None
