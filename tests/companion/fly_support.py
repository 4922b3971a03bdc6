"""Shared helpers for the companion link/fly component tests: an in-memory port, a manual
clock and an autopilot-side MAVLink packer (sysid 1, compid 1)."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink


class ManualClock:
    def __init__(self, t: float = 0.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


class MemoryPort:
    """An in-memory byte port: ``inbox`` is what the companion will read, ``sent`` what it wrote."""

    def __init__(self, clock: ManualClock | None = None) -> None:
        self.inbox = bytearray()
        self.sent: list[bytes] = []
        self.closed = False
        self.clock = clock
        self.fail_reads = False

    def read(self, timeout_s: float) -> bytes:
        if self.fail_reads:
            raise OSError("port gone")
        data = bytes(self.inbox)
        self.inbox.clear()
        if not data and self.clock is not None:
            self.clock.advance(timeout_s)
        return data

    def write(self, data: bytes) -> None:
        self.sent.append(bytes(data))

    def close(self) -> None:
        self.closed = True


class Autopilot:
    """Packs messages as an ArduPlane would send them (sysid 1, compid 1)."""

    def __init__(self, sysid: int = 1, compid: int = 1) -> None:
        self.mav = mavlink.MAVLink(None, sysid, compid)

    def pack(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def heartbeat(self, custom_mode: int = 15) -> bytes:
        return self.pack(
            mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_FIXED_WING,
                mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                custom_mode,
                mavlink.MAV_STATE_ACTIVE,
                3,
            )
        )


def parse_sent(port: MemoryPort) -> list:
    """Decode everything the companion wrote to ``port``."""
    parser = mavlink.MAVLink(None, 255, 0)
    out = []
    for buf in port.sent:
        out.extend(parser.parse_buffer(buf) or [])
    return out


class FakeVehicle:
    """A minimal ArduPlane stand-in for component tests: flies straight north at 23 m/s,
    honours DO_SET_MODE, answers guided setpoints (ACCEPTED in GUIDED, FAILED otherwise) and
    sends HEARTBEAT at 4 Hz, GLOBAL_POSITION_INT at 10 Hz, HOME_POSITION once, all on its own
    vehicle time."""

    def __init__(self, port: MemoryPort, mode: int = 10, lat_e7=-198700000, lon_e7=-439600000):
        self.port = port
        self.ap = Autopilot()
        self.mode = mode
        self.t_ms = 0
        self.north_m = 0.0
        self.lat0, self.lon0 = lat_e7, lon_e7
        self.received: list[tuple[int, object]] = []  # (t_ms, message)
        self.parser = mavlink.MAVLink(None, 1, 1)
        self.traffic: list[bytes] = []
        self.params = {"NAVL1_PERIOD": 20.0, "WP_LOITER_RAD": 80.0}

    def _read_companion(self) -> None:
        for buf in self.port.sent:
            for msg in self.parser.parse_buffer(buf) or []:
                self.received.append((self.t_ms, msg))
                self._react(msg)
        self.port.sent.clear()

    def _react(self, msg) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_DO_SET_MODE:
            self.mode = int(msg.param2)
            self._ack(msg.command, mavlink.MAV_RESULT_ACCEPTED)
        elif kind == "PARAM_REQUEST_READ":
            name = msg.param_id
            name = name.decode() if isinstance(name, bytes) else name
            name = name.split("\x00", 1)[0]
            if name in self.params:
                self.port.inbox += self.ap.pack(
                    mavlink.MAVLink_param_value_message(
                        name.encode(), self.params[name], mavlink.MAV_PARAM_TYPE_REAL32, 3, 0
                    )
                )
        elif kind == "COMMAND_INT":
            ok = self.mode == 15
            self._ack(msg.command, mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_FAILED)
        elif kind == "COMMAND_LONG":
            self._ack(msg.command, mavlink.MAV_RESULT_ACCEPTED)
            if msg.command == 512 and int(msg.param1) == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
                self.port.inbox += self.ap.pack(
                    mavlink.MAVLink_home_position_message(
                        self.lat0, self.lon0, 850000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
                    )
                )

    def _ack(self, command, result) -> None:
        self.port.inbox += self.ap.pack(mavlink.MAVLink_command_ack_message(command, result))

    def step_ms(self, dt_ms: int = 25) -> None:
        """Advance vehicle time by ``dt_ms`` and emit what is due."""
        self._read_companion()
        self.t_ms += dt_ms
        self.north_m += 23.0 * dt_ms * 1e-3
        if self.t_ms % 250 == 0:
            self.port.inbox += self.ap.heartbeat(self.mode)
        if self.t_ms % 100 == 0:
            lat = self.lat0 + int(round(self.north_m / 111_000.0 * 1e7))  # roughly, fine here
            self.port.inbox += self.ap.pack(
                mavlink.MAVLink_global_position_int_message(
                    self.t_ms, lat, self.lon0, 970000, 120000, 2300, 0, 0, 0
                )
            )
            for buf in self.traffic:
                self.port.inbox += buf
            self.traffic.clear()

    def sent_of(self, kind: str, command: int | None = None) -> list[tuple[int, object]]:
        return [
            (t, m)
            for t, m in self.received
            if m.get_type() == kind and (command is None or m.command == command)
        ]


def start_up_by_hand(link, clock, vehicle, config, plan, steps: int = 20):
    """A :class:`companion.fly.startup.FlySetup` after ``steps`` vehicle steps of 25 ms (no
    downloads: ``plan`` is given): the decoder is made once the link knows the vehicle, and
    everything it decoded from then on is the backlog."""
    from companion.decode import Decoder, StateAssembler
    from companion.fly.startup import FlySetup

    decoder = None
    backlog = []
    for _ in range(steps):
        vehicle.step_ms()
        clock.advance(0.025)
        msgs = link.poll()
        if decoder is None and link.target_system is not None:
            decoder = Decoder(link.target_system, StateAssembler(None))
        for msg in msgs if decoder is not None else ():
            backlog.extend(decoder.decode(msg))
    assert decoder is not None, "the vehicle was not heard"
    return FlySetup(link, decoder, plan, config, {}, tuple(backlog))
