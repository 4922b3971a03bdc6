"""Inbound MAVLink handling for the emulator: commands, modes, parameters, streams, guided.

Inputs: one decoded pymavlink message at a time (``handle(msg, now_s)``), the autopilot
(:class:`fdm.autopilot.Autopilot`), the parameter store, the stream scheduler, the telemetry
encoder and a ``snapshot()`` callable giving ``(t_s, state)`` for messages sent on request.
Outputs: the replies for the link the message came from (COMMAND_ACK, PARAM_VALUE,
MESSAGE_INTERVAL, requested messages, MISSION_ACK for guided items). State: counters only
(:attr:`CommandHandler.counters`); everything else lives in the objects it drives. No sockets,
no clocks (``now_s`` is sim time).

Every COMMAND_LONG / COMMAND_INT addressed to us gets exactly one COMMAND_ACK:
UNSUPPORTED for commands not emulated, DENIED for invalid parameters (NaN where a number is
needed, out of range), FAILED for valid requests that cannot be carried out now (ArduPlane's
answers, e.g. a GUIDED_CHANGE_* outside GUIDED, a DO_REPOSITION without the change-mode flag
outside GUIDED, REQUEST_MESSAGE of a message that is not emulated).

SETUP_SIGNING (to us) as ArduPilot's GCS_Signing: refused while armed with STATUSTEXT "ERROR:
Won't setup signing when armed"; otherwise the key and initial timestamp go to
``on_setup_signing(key, initial_timestamp)`` (the sim re-keys every endpoint; a key of all zeros
switches signing off). No ACK, as ArduPilot sends none.

TIMESYNC requests (tc1 = 0) are answered with tc1 = sim time in ns. MAVLink FTP requests get
NAK UnknownCommand (no file system is emulated).

Guided steering as ArduPlane: COMMAND_INT DO_REPOSITION (x/y degE7, z per frame; param2 bit 0
switches to GUIDED; param3 > 0 loiter radius; param4 != 0 counter-clockwise), MISSION_ITEM_INT
current=2 in GUIDED (current=3: altitude only), GUIDED_CHANGE_HEADING (param1 0 course over
ground, 1 heading — both flown as a course here; param2 degrees in [0, 360); param3 lateral
acceleration limit m/s^2), GUIDED_CHANGE_SPEED (param1 0 airspeed, param2 within
AIRSPEED_MIN..MAX, param3 acceleration), GUIDED_CHANGE_ALTITUDE (z in GLOBAL or
GLOBAL_RELATIVE_ALT frames, param3 rate), SET_POSITION_TARGET_GLOBAL_INT (altitude only: lat/lon
are ignored, as Plane does), SET_ATTITUDE_TARGET in GUIDED (the quaternion's roll, held 3 s;
pitch, body rates and thrust are not emulated).

Altitudes in global frames follow :func:`mission.conventions.altitude_above_origin_m` (AMSL in
GLOBAL(_INT), above the current home in the relative and terrain frames); a COMMAND_LONG's
position is above home, except DO_SET_HOME's, which is AMSL (ArduPilot's frame for it).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fdm.autopilot import AUTO, GUIDED, LOITER, RTL, Autopilot
from fdm.params import ParamStore
from fdm.telemetry import DATA_STREAM_GROUPS, StreamScheduler, TelemetryEncoder
from mission.conventions import (
    FRAME_ALTITUDE,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    GLOBAL_FRAMES,
    AltitudeReference,
    altitude_above_origin_m,
)
from mission.frames import geodetic_to_ned

__all__ = ["CommandHandler", "MESSAGE_IDS"]

_C = mavlink
ACCEPTED = _C.MAV_RESULT_ACCEPTED
DENIED = _C.MAV_RESULT_DENIED
FAILED = _C.MAV_RESULT_FAILED
UNSUPPORTED = _C.MAV_RESULT_UNSUPPORTED

#: message name -> id for everything the telemetry encoder can produce.
MESSAGE_IDS: dict[str, int] = {
    name: getattr(_C, f"MAVLINK_MSG_ID_{name}") for name in TelemetryEncoder().names()
}
_NAMES_BY_ID = {v: k for k, v in MESSAGE_IDS.items()}
#: GUIDED_CHANGE_ALTITUDE takes AMSL and above-home altitudes only (ArduPlane denies the rest).
_CHANGE_ALTITUDE_FRAMES = frozenset(
    frame for frame, ref in FRAME_ALTITUDE.items() if ref is not AltitudeReference.TERRAIN
)
#: The frame a COMMAND_LONG's position is in (it carries none): ArduPilot takes DO_SET_HOME's
#: altitude as AMSL, every other position as above home.
_COMMAND_LONG_FRAMES = {_C.MAV_CMD_DO_SET_HOME: FRAME_GLOBAL}
_MAX_ALT_ABOVE_HOME_M = 10000.0
_FTP_ACK, _FTP_NAK, _FTP_ERR_UNKNOWN_COMMAND = 128, 129, 7  # MAVLink FTP opcodes / errors


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class _Cmd:
    """COMMAND_LONG and COMMAND_INT seen the same way (positions as degE7 + z)."""

    __slots__ = ("command", "p1", "p2", "p3", "p4", "x", "y", "z", "frame", "is_int", "msg")

    def __init__(self, msg) -> None:
        self.msg = msg
        self.command = msg.command
        self.p1, self.p2, self.p3, self.p4 = msg.param1, msg.param2, msg.param3, msg.param4
        if msg.get_type() == "COMMAND_INT":
            self.is_int = True
            self.x, self.y, self.z, self.frame = msg.x, msg.y, msg.z, msg.frame
        else:
            self.is_int = False
            lat, lon = msg.param5, msg.param6
            ok = _finite(lat, lon) and abs(lat) <= 90 and abs(lon) <= 180
            self.x = int(round(lat * 1e7)) if ok else 2**31 - 1
            self.y = int(round(lon * 1e7)) if ok else 2**31 - 1
            self.z = msg.param7
            self.frame = _COMMAND_LONG_FRAMES.get(msg.command, FRAME_GLOBAL_RELATIVE_ALT)


class CommandHandler:
    """Routes inbound messages to the autopilot, parameters and streams; builds the replies."""

    def __init__(
        self,
        autopilot: Autopilot,
        params: ParamStore,
        scheduler: StreamScheduler,
        encoder: TelemetryEncoder,
        snapshot: Callable[[], tuple[float, object]],
        *,
        system_id: Callable[[], int],
        component_id: int = _C.MAV_COMP_ID_AUTOPILOT1,
    ) -> None:
        self.ap = autopilot
        self.params = params
        self.scheduler = scheduler
        self.encoder = encoder
        self.snapshot = snapshot
        self._system_id = system_id
        self.component_id = component_id
        self.counters: dict[str, int] = {
            "commands": 0,
            "accepted": 0,
            "denied": 0,
            "failed": 0,
            "unsupported": 0,
            "not_for_us": 0,
            "ignored": 0,
            "bad_setpoints": 0,
            "setup_signing": 0,
            "setup_signing_refused": 0,
        }
        self._command_handlers: dict[int, Callable[[_Cmd, float], tuple[int, list]]] = {
            _C.MAV_CMD_DO_SET_MODE: self._do_set_mode,
            _C.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            _C.MAV_CMD_MISSION_START: self._mission_start,
            _C.MAV_CMD_DO_REPOSITION: self._do_reposition,
            _C.MAV_CMD_GUIDED_CHANGE_SPEED: self._change_speed,
            _C.MAV_CMD_GUIDED_CHANGE_ALTITUDE: self._change_altitude,
            _C.MAV_CMD_GUIDED_CHANGE_HEADING: self._change_heading,
            _C.MAV_CMD_NAV_RETURN_TO_LAUNCH: self._rtl,
            _C.MAV_CMD_NAV_LOITER_UNLIM: self._loiter,
            _C.MAV_CMD_DO_SET_HOME: self._set_home,
            _C.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            _C.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._request_capabilities,
            _C.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_message_interval,
            _C.MAV_CMD_GET_MESSAGE_INTERVAL: self._get_message_interval,
            _C.MAV_CMD_GET_HOME_POSITION: self._get_home_position,
            _C.MAV_CMD_DO_CHANGE_SPEED: self._do_change_speed,
            _C.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_mission_current,
        }
        self.on_home_changed: Callable[[], None] | None = None
        self.on_setup_signing: Callable[[bytes, int], None] | None = None
        self._streams: Callable[[], StreamScheduler] | None = None

    def _sched(self) -> StreamScheduler:
        return self.scheduler if self._streams is None else self._streams()

    # ------------------------------------------------------------------ routing

    @property
    def system_id(self) -> int:
        return self._system_id()

    def _for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.system_id) or tc not in (0, self.component_id):
            self.counters["not_for_us"] += 1
            return False
        return True

    def handle(self, msg, now_s: float, streams: Callable[[], StreamScheduler] | None = None):
        """One inbound message (not mission protocol: the sim gives those to the mission
        server). Returns the replies for the sender's link. ``streams()`` gives the stream
        scheduler of the sender's link (called only when a rate changes or is read); by
        default the shared one."""
        self._streams = streams
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.get_srcSystem() != self.system_id or msg.get_srcComponent() != self.component_id:
                self.ap.heartbeat_from(msg.get_srcSystem(), now_s)
            return []
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            if not self._for_us(msg):
                return []
            return self._command(msg, now_s)
        if kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            if not self._for_us(msg):
                return []
            return self.params.handle(msg)
        if kind == "SET_MODE":
            if msg.target_system != self.system_id:
                self.counters["not_for_us"] += 1
                return []
            result = self._mode_result(msg.base_mode, msg.custom_mode)
            return [self._ack(_C.MAV_CMD_DO_SET_MODE, result, msg)]
        if kind == "REQUEST_DATA_STREAM":
            if not self._for_us(msg):
                return []
            self._request_data_stream(msg, now_s)
            return []
        if kind == "SET_POSITION_TARGET_GLOBAL_INT":
            if self._for_us(msg):
                self._position_target(msg)
            return []
        if kind == "FILE_TRANSFER_PROTOCOL":
            if not self._for_us(msg) or msg.target_network != 0:
                return []
            return self._ftp_nak(msg)
        if kind == "SETUP_SIGNING":
            if self._for_us(msg):
                self._setup_signing(msg)
            return []
        if kind == "TIMESYNC":
            if msg.tc1 == 0:  # a request: answer with our (sim) clock, as ArduPilot does
                return [_C.MAVLink_timesync_message(int(round(now_s * 1e9)), msg.ts1)]
            return []
        if kind == "SET_ATTITUDE_TARGET":
            if self._for_us(msg):
                self._attitude_target(msg, now_s)
            return []
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and msg.current in (2, 3):
            if not self._for_us(msg):
                return []
            return [self._guided_item(msg)]
        self.counters["ignored"] += 1
        return []

    @staticmethod
    def is_guided_item(msg) -> bool:
        """True for MISSION_ITEM(_INT) with current 2/3 (guided, not mission protocol)."""
        return msg.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM") and msg.current in (2, 3)

    def _ack(self, command: int, result: int, msg) -> object:
        return _C.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )

    def _command(self, msg, now_s: float) -> list:
        self.counters["commands"] += 1
        cmd = _Cmd(msg)
        handler = self._command_handlers.get(cmd.command)
        if handler is None:
            result, extra = UNSUPPORTED, []
        else:
            try:
                result, extra = handler(cmd, now_s)
            except (ValueError, OverflowError, TypeError):
                result, extra = DENIED, []
        name = {ACCEPTED: "accepted", DENIED: "denied", FAILED: "failed"}.get(result, "unsupported")
        self.counters[name] += 1
        return [self._ack(cmd.command, result, msg), *extra]

    def _setup_signing(self, msg) -> None:
        if self.ap.armed:
            self.counters["setup_signing_refused"] += 1
            self.ap.say("ERROR: Won't setup signing when armed", _C.MAV_SEVERITY_ERROR)
            return
        key = bytes(int(b) & 0xFF for b in msg.secret_key)[:32].ljust(32, b"\0")
        self.counters["setup_signing"] += 1
        if self.on_setup_signing is not None:
            self.on_setup_signing(key, int(msg.initial_timestamp))

    # ------------------------------------------------------------------ modes, arming

    def _mode_result(self, base_mode: float, custom_mode: float) -> int:
        if (
            not _finite(base_mode, custom_mode)
            or custom_mode < 0
            or custom_mode != int(custom_mode)
        ):
            return DENIED
        if not int(base_mode) & _C.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return DENIED
        return ACCEPTED if self.ap.set_mode(int(custom_mode)) else FAILED

    def _do_set_mode(self, cmd: _Cmd, now_s: float):
        return self._mode_result(cmd.p1, cmd.p2), []

    def _arm_disarm(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p1):
            return DENIED, []
        force = cmd.p2 if _finite(cmd.p2) else 0.0
        if cmd.p1 == 1.0:
            return (ACCEPTED if self.ap.arm() else FAILED), []
        if cmd.p1 == 0.0:
            return (ACCEPTED if self.ap.disarm(force) else FAILED), []
        return DENIED, []

    def _mission_start(self, cmd: _Cmd, now_s: float):
        return (ACCEPTED if self.ap.start_mission() else FAILED), []

    def _rtl(self, cmd: _Cmd, now_s: float):
        return (ACCEPTED if self.ap.set_mode(RTL) else FAILED), []

    def _loiter(self, cmd: _Cmd, now_s: float):
        return (ACCEPTED if self.ap.set_mode(LOITER) else FAILED), []

    def _set_mission_current(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p1) or cmd.p1 < 0:
            return DENIED, []
        return (ACCEPTED if self.ap.set_current(int(cmd.p1)) else FAILED), []

    # ------------------------------------------------------------------ positions

    def _altitude_m(self, frame: int, z: float) -> float:
        """``z`` in global ``frame`` -> altitude above the origin (``mission.conventions``'
        frame rule); ValueError for a frame that is not global or a z that is not finite."""
        if not _finite(z):
            raise ValueError("altitude")
        return altitude_above_origin_m(
            frame,
            z,
            origin_alt_amsl_m=self.ap.origin.alt_amsl_m,
            home_above_origin_m=self.ap.home_altitude_m(),
        )

    def _guided_altitude_m(self, frame: int, z: float) -> float:
        """:meth:`_altitude_m` for a guided target, which must lie between home and
        ``_MAX_ALT_ABOVE_HOME_M`` above it (ValueError otherwise)."""
        alt = self._altitude_m(frame, z)
        if not 0.0 <= alt - self.ap.home_altitude_m() <= _MAX_ALT_ABOVE_HOME_M:
            raise ValueError("altitude")
        return alt

    def _location_ned(self, x: int, y: int, z: float, frame: int) -> tuple[float, float, float]:
        """degE7 + z in ``frame`` -> (north_m, east_m, altitude above origin m); raises
        ValueError for anything out of range (-> DENIED)."""
        if frame not in GLOBAL_FRAMES:
            raise ValueError("frame")
        if not (abs(x) <= 900_000_000 and abs(y) <= 1_800_000_000):
            raise ValueError("location")
        alt = self._guided_altitude_m(frame, z)
        origin = self.ap.origin
        if x == 0 and y == 0:
            t, state = self.snapshot()
            return state.north_m, state.east_m, alt
        n, e, _ = geodetic_to_ned(x * 1e-7, y * 1e-7, origin.alt_amsl_m, origin)
        return float(n), float(e), alt

    def _do_reposition(self, cmd: _Cmd, now_s: float):
        if not cmd.is_int and not _finite(cmd.msg.param5, cmd.msg.param6):
            return DENIED, []
        north, east, alt = self._location_ned(cmd.x, cmd.y, cmd.z, cmd.frame)
        flags = int(cmd.p2) if _finite(cmd.p2) else 0
        if not (flags & _C.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) and self.ap.mode != GUIDED:
            return FAILED, []
        if not self.ap.set_mode(GUIDED):
            return FAILED, []
        radius = cmd.p3 if _finite(cmd.p3) and cmd.p3 > 0 else None
        ccw = _finite(cmd.p4) and cmd.p4 != 0.0
        self.ap.guided_reposition(north, east, alt, radius, (not ccw) if radius else None)
        return ACCEPTED, []

    def _guided_item(self, msg) -> object:
        def ack(result: int) -> object:
            return _C.MAVLink_mission_ack_message(
                msg.get_srcSystem(), msg.get_srcComponent(), result, msg.mission_type
            )

        if self.ap.mode != GUIDED:
            return ack(_C.MAV_MISSION_ERROR)
        if msg.get_type() == "MISSION_ITEM_INT":
            x, y = msg.x, msg.y
        else:
            if not _finite(msg.x, msg.y):
                self.counters["bad_setpoints"] += 1
                return ack(_C.MAV_MISSION_INVALID_PARAM5_X)
            x, y = int(round(msg.x * 1e7)), int(round(msg.y * 1e7))
        if not _finite(msg.z):
            self.counters["bad_setpoints"] += 1
            return ack(_C.MAV_MISSION_INVALID_PARAM7)
        try:
            north, east, alt = self._location_ned(x, y, msg.z, msg.frame)
        except ValueError:
            self.counters["bad_setpoints"] += 1
            return ack(_C.MAV_MISSION_INVALID)
        if msg.current == 3:
            self.ap.change_mission_altitude(alt)
        else:
            self.ap.guided_reposition(north, east, alt)
        return ack(_C.MAV_MISSION_ACCEPTED)

    def _position_target(self, msg) -> None:
        if self.ap.mode != GUIDED:
            self.counters["ignored"] += 1
            return
        if msg.type_mask & _C.POSITION_TARGET_TYPEMASK_Z_IGNORE:
            return
        try:
            alt = self._guided_altitude_m(msg.coordinate_frame, msg.alt)
        except ValueError:
            self.counters["bad_setpoints"] += 1
            return
        self.ap.guided_altitude(alt)

    def _ftp_nak(self, msg) -> list:
        """No file system is emulated: every MAVLink FTP request gets NAK UnknownCommand, so
        a client (MAVProxy fetching @PARAM/param.pck) falls back at once instead of timing
        out."""
        payload = bytes(msg.payload)
        if len(payload) < 12 or payload[3] >= _FTP_ACK:
            return []
        seq = (payload[0] | (payload[1] << 8)) + 1
        reply = bytearray(251)
        reply[0:2] = (seq & 0xFFFF).to_bytes(2, "little")
        reply[2] = payload[2]  # session
        reply[3] = _FTP_NAK
        reply[4] = 1  # size: one error byte
        reply[5] = payload[3]  # the request's opcode
        reply[12] = _FTP_ERR_UNKNOWN_COMMAND
        self.counters["ignored"] += 1
        return [
            _C.MAVLink_file_transfer_protocol_message(
                0, msg.get_srcSystem(), msg.get_srcComponent(), list(reply)
            )
        ]

    def _attitude_target(self, msg, now_s: float) -> None:
        if self.ap.mode != GUIDED:
            self.counters["ignored"] += 1
            return
        if msg.type_mask & _C.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
            return
        w, x, y, z = msg.q
        if not _finite(w, x, y, z) or abs(w * w + x * x + y * y + z * z - 1.0) > 0.1:
            self.counters["bad_setpoints"] += 1
            return
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        self.ap.guided_roll(roll, now_s)

    # ------------------------------------------------------------------ guided slews

    def _change_speed(self, cmd: _Cmd, now_s: float):
        if self.ap.mode != GUIDED:
            return FAILED, []
        if not _finite(cmd.p1, cmd.p2) or int(cmd.p1) != _C.SPEED_TYPE_AIRSPEED:
            return DENIED, []
        lo, hi = self.params.get("AIRSPEED_MIN"), self.params.get("AIRSPEED_MAX")
        if not lo <= cmd.p2 <= hi:
            return DENIED, []
        accel = cmd.p3 if _finite(cmd.p3) else 0.0
        self.ap.guided_speed(cmd.p2, accel)
        return ACCEPTED, []

    def _change_altitude(self, cmd: _Cmd, now_s: float):
        if self.ap.mode != GUIDED:
            return FAILED, []
        if cmd.z in (-1.0, 0.0) or cmd.frame not in _CHANGE_ALTITUDE_FRAMES:
            return DENIED, []
        try:
            alt = self._guided_altitude_m(cmd.frame, cmd.z)
        except ValueError:
            return DENIED, []
        rate = cmd.p3 if _finite(cmd.p3) else 0.0
        self.ap.guided_altitude(alt, rate)
        return ACCEPTED, []

    def _change_heading(self, cmd: _Cmd, now_s: float):
        if self.ap.mode != GUIDED:
            return FAILED, []
        if not _finite(cmd.p1, cmd.p2) or not 0.0 <= cmd.p2 < 360.0:
            return DENIED, []
        if int(cmd.p1) not in (_C.HEADING_TYPE_COURSE_OVER_GROUND, _C.HEADING_TYPE_HEADING):
            return DENIED, []
        accel = cmd.p3 if _finite(cmd.p3) and cmd.p3 > 0 else math.inf
        course = math.radians(cmd.p2)
        self.ap.guided_heading(math.atan2(math.sin(course), math.cos(course)), accel)
        return ACCEPTED, []

    def _do_change_speed(self, cmd: _Cmd, now_s: float):
        if self.ap.mode not in (GUIDED, AUTO):
            return FAILED, []
        if not _finite(cmd.p2) or cmd.p2 <= 0:
            return DENIED, []
        lo, hi = self.params.get("AIRSPEED_MIN"), self.params.get("AIRSPEED_MAX")
        if not lo <= cmd.p2 <= hi:
            return DENIED, []
        if self.ap.mode == GUIDED:
            self.ap.guided_speed(cmd.p2, 0.0)
        else:
            self.ap.set_speed_override(float(cmd.p2))
        return ACCEPTED, []

    def _set_home(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p1):
            return DENIED, []
        if cmd.p1 == 1.0:
            t, state = self.snapshot()
            north, east, alt = state.north_m, state.east_m, -state.down_m
        else:
            if cmd.frame not in GLOBAL_FRAMES or not _finite(cmd.z):
                return DENIED, []
            if not (abs(cmd.x) <= 900_000_000 and abs(cmd.y) <= 1_800_000_000):
                return DENIED, []
            if cmd.x == 0 and cmd.y == 0:
                return DENIED, []
            origin = self.ap.origin
            n, e, _ = geodetic_to_ned(cmd.x * 1e-7, cmd.y * 1e-7, origin.alt_amsl_m, origin)
            north, east = float(n), float(e)
            alt = self._altitude_m(cmd.frame, cmd.z)
        self.ap.set_home(north, east, alt)
        if self.on_home_changed is not None:
            self.on_home_changed()
        return ACCEPTED, []

    # ------------------------------------------------------------------ streams

    def _build_now(self, name: str) -> list:
        t_s, state = self.snapshot()
        msg = self.encoder.build(name, t_s, state, self.ap)
        return [] if msg is None else [msg]

    def _request_message(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p1) or cmd.p1 < 0:
            return DENIED, []
        name = _NAMES_BY_ID.get(int(cmd.p1))
        if name is None:
            return FAILED, []
        return ACCEPTED, self._build_now(name)

    def _request_capabilities(self, cmd: _Cmd, now_s: float):
        return ACCEPTED, self._build_now("AUTOPILOT_VERSION")

    def _get_home_position(self, cmd: _Cmd, now_s: float):
        return ACCEPTED, self._build_now("HOME_POSITION")

    def _set_message_interval(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p1, cmd.p2) or cmd.p1 < 0:
            return DENIED, []
        name = _NAMES_BY_ID.get(int(cmd.p1))
        if name is None or not self.scheduler.supports(name):
            return FAILED, []
        interval_us = cmd.p2
        if interval_us == -1:
            self._sched().set_rate(name, 0.0, now_s)
        elif interval_us == 0:
            self._sched().reset(name, now_s)
        elif interval_us > 0:
            self._sched().set_rate(name, 1e6 / max(interval_us, 1000.0), now_s)
        else:
            return DENIED, []
        return ACCEPTED, []

    def _get_message_interval(self, cmd: _Cmd, now_s: float):
        if not _finite(cmd.p1) or cmd.p1 < 0:
            return DENIED, []
        name = _NAMES_BY_ID.get(int(cmd.p1))
        if name is None or not self.scheduler.supports(name):
            return FAILED, []
        rate = self._sched().rate_hz(name)
        interval = int(round(1e6 / rate)) if rate > 0 else -1
        return ACCEPTED, [_C.MAVLink_message_interval_message(int(cmd.p1), interval)]

    def _request_data_stream(self, msg, now_s: float) -> None:
        rate = float(msg.req_message_rate) if msg.start_stop else 0.0
        if msg.req_stream_id == _C.MAV_DATA_STREAM_ALL:
            groups = list(DATA_STREAM_GROUPS.values())
        else:
            group = DATA_STREAM_GROUPS.get(msg.req_stream_id)
            if group is None:
                self.counters["ignored"] += 1
                return
            groups = [group]
        for group in groups:
            for name in group:
                self._sched().set_rate(name, rate, now_s)
