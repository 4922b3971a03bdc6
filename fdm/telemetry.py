"""Telemetry: ArduPlane-style message encoders and the stream scheduler, all from sim time.

Inputs: the aircraft's truth state (``fdm.aircraft.AircraftState``, SI/NED), the autopilot's
public status (any object with the attributes :class:`fdm.autopilot.Autopilot` exposes: mode,
armed, home, mission_seq, mission_total, mission_state, nav_roll_rad, target_bearing_rad,
wp_distance_m, altitude_error_m, airspeed_error_m_s) and sim time ``t_s``. Outputs: pymavlink
message objects (the endpoint packs and sends them). State: per-message intervals and next-due
times (:class:`StreamScheduler`). No sockets, no wall clock.

Personalities (:mod:`fdm.personality`): an autopilot object may carry its own HEARTBEAT and
MISSION_CURRENT encoding (``heartbeat_fields()``, ``mission_current_fields()``, as
:class:`fdm.px4.Px4Autopilot` does); without them the ArduPlane encoding below is used.
AUTOPILOT_VERSION's capabilities and version are the encoder's (``capabilities``,
``flight_sw_version``; ArduPilot's by default).

Units are converted here and only here: degE7, mm, cm/s, cdeg, ms since boot
(``time_boot_ms = round((t_s - boot_s) * 1000)``, ``time_usec`` likewise; ``boot_s`` is 0
until an injected autopilot reboot, :mod:`fdm.faults`).

Default rates (Hz) are those a GCS gets from ArduPlane SITL after MAVProxy's usual stream
request, with the position stream at 10 Hz: HEARTBEAT 1, SYS_STATUS 1, GPS_RAW_INT 2,
MISSION_CURRENT 1, NAV_CONTROLLER_OUTPUT 2, GLOBAL_POSITION_INT 10, ATTITUDE 10, VFR_HUD 4,
WIND 1, HOME_POSITION 0.2. As in ArduPilot, SET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM
change the rates of the link they arrive on only (the sim gives such a link its own
scheduler, a :meth:`StreamScheduler.copy` of the shared one).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.conventions import ARDUPLANE_MODE_NUMBERS

__all__ = [
    "MODE_NUMBERS",
    "MODE_NAMES",
    "FLOWN_MODES",
    "base_mode_flags",
    "StreamScheduler",
    "TelemetryEncoder",
    "DEFAULT_RATES_HZ",
    "DATA_STREAM_GROUPS",
    "CAPABILITIES",
    "FLIGHT_SW_VERSION",
]

#: The modes this emulator flies (ArduPlane's names).
FLOWN_MODES = ("MANUAL", "CIRCLE", "FBWA", "AUTO", "RTL", "LOITER", "TAKEOFF", "GUIDED")
#: ArduPlane custom_mode numbers (``mission.conventions``) of the modes this emulator flies.
MODE_NUMBERS: dict[str, int] = {name: ARDUPLANE_MODE_NUMBERS[name] for name in FLOWN_MODES}
MODE_NAMES: dict[int, str] = {number: name for name, number in MODE_NUMBERS.items()}

_F = mavlink
#: Modes in which ArduPlane sets MAV_MODE_FLAG_GUIDED_ENABLED.
_GUIDED_LIKE = frozenset(
    MODE_NUMBERS[name] for name in ("CIRCLE", "AUTO", "RTL", "LOITER", "TAKEOFF", "GUIDED")
)


def base_mode_flags(mode: int, armed: bool) -> int:
    """HEARTBEAT.base_mode as ArduPlane computes it (stick mixing on, the default)."""
    flags = _F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if mode != MODE_NUMBERS["MANUAL"]:
        flags |= _F.MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode in _GUIDED_LIKE:
        flags |= _F.MAV_MODE_FLAG_GUIDED_ENABLED
    if armed:
        flags |= _F.MAV_MODE_FLAG_SAFETY_ARMED
    return flags


#: MAV_PROTOCOL_CAPABILITY bits ArduPilot reports (and this emulator honours).
CAPABILITIES = (
    _F.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | _F.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | _F.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | _F.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | _F.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | _F.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | _F.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | _F.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
#: 4.5.7-official, packed as ArduPilot packs it (major, minor, patch, FIRMWARE_VERSION_TYPE).
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (7 << 8) | _F.FIRMWARE_VERSION_TYPE_OFFICIAL

DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "GPS_RAW_INT": 2.0,
    "MISSION_CURRENT": 1.0,
    "NAV_CONTROLLER_OUTPUT": 2.0,
    "GLOBAL_POSITION_INT": 10.0,
    "ATTITUDE": 10.0,
    "VFR_HUD": 4.0,
    "WIND": 1.0,
    "HOME_POSITION": 0.2,
    "LOCAL_POSITION_NED": 0.0,
    "EXTENDED_SYS_STATE": 0.0,
    "POSITION_TARGET_GLOBAL_INT": 0.0,
    "SYSTEM_TIME": 0.0,
}

#: REQUEST_DATA_STREAM groups -> the messages of ArduPilot's groups that are emulated here.
DATA_STREAM_GROUPS: dict[int, tuple[str, ...]] = {
    _F.MAV_DATA_STREAM_EXTENDED_STATUS: (
        "SYS_STATUS",
        "MISSION_CURRENT",
        "GPS_RAW_INT",
        "NAV_CONTROLLER_OUTPUT",
        "POSITION_TARGET_GLOBAL_INT",
    ),
    _F.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    _F.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    _F.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    _F.MAV_DATA_STREAM_EXTRA3: ("WIND", "SYSTEM_TIME"),
    _F.MAV_DATA_STREAM_RAW_SENSORS: (),
    _F.MAV_DATA_STREAM_RC_CHANNELS: (),
    _F.MAV_DATA_STREAM_RAW_CONTROLLER: (),
}

_SENSORS = (
    _F.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | _F.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | _F.MAV_SYS_STATUS_SENSOR_3D_MAG
    | _F.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | _F.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    | _F.MAV_SYS_STATUS_SENSOR_GPS
    | _F.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | _F.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | _F.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | _F.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | _F.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | _F.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | _F.MAV_SYS_STATUS_AHRS
    | _F.MAV_SYS_STATUS_SENSOR_BATTERY
)


def _cdeg(angle_rad: float) -> int:
    return int(round(math.degrees(angle_rad) * 100.0)) % 36000


class StreamScheduler:
    """Which periodic messages are due at sim time ``t_s``. Rates in Hz; 0 disables."""

    def __init__(self, rates_hz: dict[str, float] | None = None) -> None:
        self._defaults = dict(DEFAULT_RATES_HZ if rates_hz is None else rates_hz)
        self._interval: dict[str, float] = {}
        self._next: dict[str, float] = {}
        for name, rate in self._defaults.items():
            self.set_rate(name, rate)
        self._earliest = min(self._next.values(), default=math.inf)

    def names(self) -> list[str]:
        return list(self._defaults)

    def copy(self, now_s: float) -> StreamScheduler:
        """A scheduler with this one's defaults and current rates, starting at ``now_s``
        (for a link that sets its own rates)."""
        other = StreamScheduler(self._defaults)
        for name in self._defaults:
            other.set_rate(name, 0.0)
            other.set_rate(name, self.rate_hz(name), now_s)
        return other

    def supports(self, name: str) -> bool:
        return name in self._defaults

    def rate_hz(self, name: str) -> float:
        interval = self._interval.get(name, 0.0)
        return 0.0 if interval <= 0.0 else 1.0 / interval

    def set_rate(self, name: str, rate_hz: float, now_s: float = 0.0) -> None:
        """Stream ``name`` at ``rate_hz`` from ``now_s`` (<= 0 or non-finite: off). Asking
        again for the rate a stream already has keeps its phase: a client that re-requests
        its streams (after a link loss) neither gets an extra message nor shifts the stream."""
        if name not in self._defaults:
            raise ValueError(f"no stream for message {name!r}")
        if not math.isfinite(rate_hz) or rate_hz <= 0.0:
            self._interval[name] = 0.0
            self._next.pop(name, None)
        else:
            interval = 1.0 / rate_hz
            if self._interval.get(name) == interval and name in self._next:
                return  # the same rate again (a re-request) keeps the stream's phase
            self._interval[name] = interval
            self._next[name] = now_s
        self._earliest = min(self._next.values(), default=math.inf)

    def reset(self, name: str, now_s: float = 0.0) -> None:
        """Back to the default rate (SET_MESSAGE_INTERVAL with interval 0)."""
        self.set_rate(name, self._defaults[name], now_s)

    def due(self, t_s: float) -> list[str]:
        """Names due now; each is rescheduled one interval later (no bursts after a stall).
        Sim time is a sum of steps, so "now" is within 1 ns of the due time (a 10 Hz stream on
        the 60 Hz steps goes out every 6th step, not sometimes the 7th)."""
        t_s += 1e-9
        if t_s < self._earliest:
            return []
        out = []
        for name, next_t in self._next.items():
            if t_s >= next_t:
                out.append(name)
                interval = self._interval[name]
                self._next[name] = max(next_t + interval, t_s + 0.5 * interval)
        self._earliest = min(self._next.values(), default=math.inf)
        return out


class TelemetryEncoder:
    """Builds each telemetry message from the state and autopilot status at sim time."""

    def __init__(
        self,
        wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
        *,
        capabilities: int = CAPABILITIES,
        flight_sw_version: int = FLIGHT_SW_VERSION,
    ) -> None:
        self.wind_ned_m_s = wind_ned_m_s
        self.capabilities = int(capabilities)  # AUTOPILOT_VERSION (the personality's)
        self.flight_sw_version = int(flight_sw_version)
        self.boot_s = 0.0  # sim time of the last boot (an autopilot reboot moves it)
        self._builders = {
            "HEARTBEAT": self.heartbeat,
            "SYS_STATUS": self.sys_status,
            "GPS_RAW_INT": self.gps_raw_int,
            "MISSION_CURRENT": self.mission_current,
            "NAV_CONTROLLER_OUTPUT": self.nav_controller_output,
            "GLOBAL_POSITION_INT": self.global_position_int,
            "ATTITUDE": self.attitude,
            "VFR_HUD": self.vfr_hud,
            "WIND": self.wind,
            "HOME_POSITION": self.home_position,
            "LOCAL_POSITION_NED": self.local_position_ned,
            "EXTENDED_SYS_STATE": self.extended_sys_state,
            "POSITION_TARGET_GLOBAL_INT": self.position_target_global_int,
            "SYSTEM_TIME": self.system_time,
            "AUTOPILOT_VERSION": self.autopilot_version,
        }

    def names(self) -> list[str]:
        return list(self._builders)

    def build(self, name: str, t_s: float, state, ap):
        """The message ``name`` now, or None if there is nothing to say (e.g. no home).
        Its boot time (``time_boot_ms``, ``time_usec``) is ``t_s - boot_s``."""
        return self._builders[name](t_s - self.boot_s, state, ap)

    # -- encoders ---------------------------------------------------------------------------

    def heartbeat(self, t_s, state, ap):
        fields = getattr(ap, "heartbeat_fields", None)
        if fields is not None:  # the autopilot knows its own encoding (fdm.px4)
            autopilot, base_mode, custom_mode, status = fields()
        else:
            status = _F.MAV_STATE_ACTIVE if ap.armed else _F.MAV_STATE_STANDBY
            if getattr(ap, "failsafe", False):
                status = _F.MAV_STATE_CRITICAL
            autopilot = _F.MAV_AUTOPILOT_ARDUPILOTMEGA
            base_mode, custom_mode = base_mode_flags(ap.mode, ap.armed), ap.mode
        return _F.MAVLink_heartbeat_message(
            _F.MAV_TYPE_FIXED_WING, autopilot, base_mode, custom_mode, status, 3
        )

    def sys_status(self, t_s, state, ap):
        # no geofence is emulated: not present, not enabled, and healthy (never breached)
        health = _SENSORS | _F.MAV_SYS_STATUS_GEOFENCE
        return _F.MAVLink_sys_status_message(
            _SENSORS, _SENSORS, health, 150, 12600, 500, 100, 0, 0, 0, 0, 0, 0, 0, 0, 0
        )

    def gps_raw_int(self, t_s, state, ap):
        return _F.MAVLink_gps_raw_int_message(
            int(round(t_s * 1e6)),
            _F.GPS_FIX_TYPE_3D_FIX,
            int(round(state.lat_deg * 1e7)),
            int(round(state.lon_deg * 1e7)),
            int(round(state.alt_amsl_m * 1000.0)),
            121,
            200,
            int(round(state.groundspeed_m_s * 100.0)),
            _cdeg(state.course_rad),
            10,
            int(round(state.alt_amsl_m * 1000.0)),
            300,
            500,
            200,
            0,
            0,
        )

    def mission_current(self, t_s, state, ap):
        fields = getattr(ap, "mission_current_fields", None)
        if fields is not None:  # the autopilot's own convention (fdm.px4: no home item)
            seq, total, mission_state, mission_mode = fields()
        else:
            total = max(int(ap.mission_total) - 1, 0)  # ArduPilot: items excluding home
            seq, mission_state = int(ap.mission_seq), int(ap.mission_state)
            mission_mode = 1 if ap.mode == 10 else 0
        return _F.MAVLink_mission_current_message(seq, total, mission_state, mission_mode)

    def nav_controller_output(self, t_s, state, ap):
        if ap.mode == MODE_NUMBERS["MANUAL"]:
            return None
        bearing = int(round(math.degrees(ap.target_bearing_rad)))
        return _F.MAVLink_nav_controller_output_message(
            math.degrees(ap.nav_roll_rad),
            math.degrees(state.pitch_rad),
            int(round(math.degrees(state.course_rad))),
            bearing,
            int(min(max(ap.wp_distance_m, 0.0), 65535.0)),
            float(ap.altitude_error_m),
            float(ap.airspeed_error_m_s),
            0.0,
        )

    def global_position_int(self, t_s, state, ap):
        home_alt = ap.home.alt_amsl_m if ap.home is not None else 0.0
        return _F.MAVLink_global_position_int_message(
            int(round(t_s * 1000.0)),
            int(round(state.lat_deg * 1e7)),
            int(round(state.lon_deg * 1e7)),
            int(round(state.alt_amsl_m * 1000.0)),
            int(round((state.alt_amsl_m - home_alt) * 1000.0)),
            int(round(state.vn_m_s * 100.0)),
            int(round(state.ve_m_s * 100.0)),
            int(round(state.vd_m_s * 100.0)),
            _cdeg(state.yaw_rad),
        )

    def attitude(self, t_s, state, ap):
        return _F.MAVLink_attitude_message(
            int(round(t_s * 1000.0)),
            state.roll_rad,
            state.pitch_rad,
            state.yaw_rad,
            state.p_rad_s,
            state.q_rad_s,
            state.r_rad_s,
        )

    def vfr_hud(self, t_s, state, ap):
        return _F.MAVLink_vfr_hud_message(
            state.airspeed_m_s,
            state.groundspeed_m_s,
            int(round(math.degrees(state.yaw_rad))) % 360,
            int(round(min(max(state.throttle, 0.0), 1.0) * 100.0)),
            state.alt_amsl_m,
            state.climb_m_s,
        )

    def wind(self, t_s, state, ap):
        wn, we, wd = self.wind_ned_m_s
        speed = math.hypot(wn, we)
        direction = math.degrees(math.atan2(-we, -wn)) % 360.0 if speed > 0 else 0.0
        return _F.MAVLink_wind_message(direction, speed, -wd)

    def home_position(self, t_s, state, ap):
        home = ap.home
        if home is None:
            return None
        return _F.MAVLink_home_position_message(
            int(round(home.lat_deg * 1e7)),
            int(round(home.lon_deg * 1e7)),
            int(round(home.alt_amsl_m * 1000.0)),
            home.north_m,
            home.east_m,
            home.down_m,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            int(round(t_s * 1e6)),
        )

    def local_position_ned(self, t_s, state, ap):
        return _F.MAVLink_local_position_ned_message(
            int(round(t_s * 1000.0)),
            state.north_m,
            state.east_m,
            state.down_m,
            state.vn_m_s,
            state.ve_m_s,
            state.vd_m_s,
        )

    def extended_sys_state(self, t_s, state, ap):
        # the SITL starts and stays airborne (no ground handling is emulated)
        return _F.MAVLink_extended_sys_state_message(
            _F.MAV_VTOL_STATE_UNDEFINED, _F.MAV_LANDED_STATE_IN_AIR
        )

    def position_target_global_int(self, t_s, state, ap):
        target = getattr(ap, "target_global", None)
        if target is None or ap.mode == MODE_NUMBERS["MANUAL"]:
            return None
        lat_deg, lon_deg, alt_amsl_m = target
        mask = 0x0FF8 | 0xF000
        return _F.MAVLink_position_target_global_int_message(
            int(round(t_s * 1000.0)),
            _F.MAV_FRAME_GLOBAL,
            mask,
            int(round(lat_deg * 1e7)),
            int(round(lon_deg * 1e7)),
            alt_amsl_m,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        )

    def system_time(self, t_s, state, ap):
        return _F.MAVLink_system_time_message(0, int(round(t_s * 1000.0)))

    def autopilot_version(self, t_s, state, ap):
        return _F.MAVLink_autopilot_version_message(
            self.capabilities,
            self.flight_sw_version,
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0,
            0,
            0x5357455256450001,  # "SWERVE" + 1: a fixed, fake board uid
            [0] * 18,
        )

    def statustext(self, severity: int, text: str):
        return _F.MAVLink_statustext_message(
            severity, text.encode("ascii", errors="replace")[:50], 0, 0
        )
