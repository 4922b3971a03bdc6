"""MAVLink -> typed state: the companion's one decode boundary for MAVLink units.

Inputs: pymavlink messages (``pymavlink.dialects.v20.ardupilotmega``) from the autopilot:
HEARTBEAT, GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD, HOME_POSITION, ADSB_VEHICLE.
Outputs: frozen dataclasses in SI units and radians — :class:`VehicleState` (ownship, local
NED about the origin), :class:`VehicleMode` (from HEARTBEAT), :class:`TrafficReport` (one
ADSB_VEHICLE, geodetic, flags kept so the tracker can honour them), :class:`Home`.
Rate: once per received message. State: :class:`StateAssembler` keeps the latest ATTITUDE and
VFR_HUD and the origin, and emits a :class:`VehicleState` for every GLOBAL_POSITION_INT.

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
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.state import VehicleState
from mission.frames import GeoOrigin, geodetic_to_ned

__all__ = [
    "ARDUPLANE_MODES",
    "MODE_NUMBERS",
    "Home",
    "StateAssembler",
    "TrafficReport",
    "VehicleMode",
    "VehicleState",
    "decode_heartbeat",
    "decode_home",
    "decode_traffic",
    "is_autopilot_heartbeat",
    "mode_name",
]

#: ArduPlane custom_mode numbers (ArduPlane/mode.h).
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
MODE_NUMBERS: dict[str, int] = {name: num for num, name in ARDUPLANE_MODES.items()}

_NON_AUTOPILOT_TYPES = frozenset(
    {
        mavlink.MAV_TYPE_GCS,
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        mavlink.MAV_TYPE_GIMBAL,
        mavlink.MAV_TYPE_ADSB,
        mavlink.MAV_TYPE_CAMERA,
    }
)


def mode_name(custom_mode: int) -> str:
    """ArduPlane mode name for a custom_mode number (``MODE<n>`` when unknown)."""
    return ARDUPLANE_MODES.get(int(custom_mode), f"MODE{int(custom_mode)}")


@dataclass(frozen=True)
class VehicleMode:
    """The autopilot's mode and arming state from one HEARTBEAT."""

    custom_mode: int
    name: str
    armed: bool
    system_status: int

    @property
    def is_guided(self) -> bool:
        return self.custom_mode == MODE_NUMBERS["GUIDED"]


@dataclass(frozen=True)
class Home:
    """HOME_POSITION, geodetic (alt AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float

    def origin(self) -> GeoOrigin:
        return GeoOrigin(self.lat_deg, self.lon_deg, self.alt_amsl_m)


@dataclass(frozen=True)
class TrafficReport:
    """One ADSB_VEHICLE in SI units; validity is in ``flags`` (ADSB_FLAGS_*), not checked here.

    ``time_s`` is the vehicle time at which the report was received (the latest time_boot_ms
    seen). ``heading_rad`` is the course over ground clockwise from north; ``hor_speed_m_s``
    the horizontal ground speed; ``ver_speed_up_m_s`` the vertical speed, positive up
    (MAVLink's convention for ADSB_VEHICLE). ``tslc_s`` time since last communication.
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


def is_autopilot_heartbeat(msg, target_system: int | None = None) -> bool:
    """True when ``msg`` is a HEARTBEAT from an autopilot (not a GCS, companion, gimbal...)."""
    if msg.get_type() != "HEARTBEAT":
        return False
    if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID or msg.type in _NON_AUTOPILOT_TYPES:
        return False
    return target_system is None or msg.get_srcSystem() == target_system


def decode_heartbeat(msg) -> VehicleMode:
    """HEARTBEAT -> :class:`VehicleMode` (ArduPlane custom modes)."""
    armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    return VehicleMode(
        custom_mode=int(msg.custom_mode),
        name=mode_name(msg.custom_mode),
        armed=armed,
        system_status=int(msg.system_status),
    )


def decode_home(msg) -> Home:
    """HOME_POSITION -> :class:`Home` (latitude/longitude degE7, altitude mm AMSL)."""
    return Home(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)


def _callsign(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0].strip()


def decode_traffic(msg, time_s: float) -> TrafficReport:
    """ADSB_VEHICLE -> :class:`TrafficReport` (degE7, mm, cdeg, cm/s -> deg, m, rad, m/s)."""
    return TrafficReport(
        time_s=float(time_s),
        icao=int(msg.ICAO_address),
        callsign=_callsign(msg.callsign),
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
        self.time_s: float | None = None
        self._attitude = (math.nan, math.nan, math.nan)
        self._airspeed_m_s = math.nan

    @property
    def origin(self) -> GeoOrigin | None:
        if self._fixed_origin is not None:
            return self._fixed_origin
        return self.home.origin() if self.home is not None else None

    @property
    def origin_source(self) -> str:
        return "scenario" if self._fixed_origin is not None else "home"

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
