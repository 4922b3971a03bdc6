"""The companion's MAVLink link: the one module in ``companion`` that touches MAVLink I/O.

Inputs: bytes from a :class:`Port` (a pymavlink transport opened by URL — ``udpin:``,
``udpout:``, ``tcp:``, ``tcpin:``, serial device — or an in-memory port in tests). Outputs:
decoded pymavlink messages from the autopilot (:meth:`Link.poll`), and bytes of the messages
the companion sends (:meth:`Link.send`), packed as MAVLink 2 with the vehicle's sysid and
component 191 (MAV_COMP_ID_ONBOARD_COMPUTER) — never sysid 255, which would mask ArduPilot's
GCS failsafe. Rate: :meth:`poll` is called by the runner's loop (it blocks at most its
timeout). State: the autopilot's identity, link health, counters, the open port.

Behaviour:
- Identity: until the autopilot's HEARTBEAT is seen the companion uses ``config.sysid``
  (default 1, ArduPilot's SYSID_THISMAV default) so that a UDP peer hears it; from then on the
  vehicle's own sysid. :meth:`wait_heartbeat` raises :class:`LinkTimeout` after the timeout.
- HEARTBEAT at 1 Hz of wall time (MAV_TYPE_ONBOARD_CONTROLLER), even while the link is lost.
- Streams: SET_MESSAGE_INTERVAL for GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD, HEARTBEAT and
  ADSB_VEHICLE (``config.stream_rates_hz``) and REQUEST_MESSAGE HOME_POSITION, on connection,
  after a reconnect, and again while GLOBAL_POSITION_INT (or HOME_POSITION) does not arrive.
- Link loss: no autopilot heartbeat for ``config.link_lost_s`` (wall) -> ``connected`` False
  (counted); a broken port (OSError) is closed and re-opened every ``config.reopen_s``; when
  the heartbeat returns the streams are requested again (``reconnects`` counted).
- Bad input: BAD_DATA (bad CRC, garbage) and messages unknown to the dialect are dropped and
  counted (``bad_data``, ``unknown``); messages from other systems are dropped (``foreign``).
- Every frame sent and every valid frame received goes to the tlog (:mod:`companion.logs`).
- Signing (``signing``, a :class:`mission.signing.Signing` with a key): every frame we send
  is signed on link id :data:`COMPANION_LINK_ID`; every frame received is checked before
  anything else looks at it — unsigned frames (except the message ids the Signing allows
  unsigned, RADIO_STATUS by default), bad signatures, replays and stale new streams are
  dropped and counted (``signing_unsigned``, ``signing_bad_signature``, ``signing_replay``,
  ``signing_stale``; ``signing_ok`` / ``signing_unsigned_allowed`` / ``signing_tx`` for the
  ones that pass and the ones we sent), in :attr:`Link.counters`. A dropped frame is not
  logged to the tlog and never reaches the decoder.

Typed values: :meth:`Link.receive` hands the decoded values (:class:`companion.decode.Decoder`)
of what :meth:`Link.poll` accepted — what the stages past the edge see. The start-up exchanges
run here too, all in one pump loop (:func:`converse`) that sends what the exchange asks,
feeds it the messages and passes every decoded value to a sink: :func:`wait_home`,
:func:`read_params` (PARAM_REQUEST_READ / PARAM_VALUE) and :func:`download` (the mission
protocol, :class:`mission.transfer.protocol.DownloadClient`).

Time: ``clock`` (monotonic seconds, wall) and ``wall_clock`` (UNIX seconds, for tlog stamps)
are injected; tests drive both by hand.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion import encode
from companion.commands import ParamRequest
from companion.decode import Decoded, Decoder, decode_param_value, is_autopilot_heartbeat
from mission.signing import ACCEPTED as SIGNING_ACCEPTED

__all__ = [
    "DEFAULT_STREAM_RATES_HZ",
    "DROP_COUNTERS",
    "Exchange",
    "HomeWait",
    "Link",
    "LinkConfig",
    "LinkError",
    "LinkTimeout",
    "Port",
    "PymavlinkPort",
    "TcpPort",
    "converse",
    "download",
    "open_port",
    "read_params",
    "wait_home",
]

COMPANION_COMPONENT = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # 191

#: Link id of our signed frames. The companion has one link; 0 is the first channel in the C
#: library's numbering (ArduPilot uses the channel number). Our stream is told apart from a
#: ground station's by (sysid, 191).
COMPANION_LINK_ID = 0

#: The counters of :class:`Link` that count received input it dropped (see "Bad input").
DROP_COUNTERS = (
    "bad_data",
    "unknown",
    "foreign",
    "before_heartbeat",
    "signing_unsigned",
    "signing_bad_signature",
    "signing_replay",
    "signing_stale",
)

#: Requested stream rates (Hz). HEARTBEAT faster than its usual 1 Hz so that a mode change
#: by a pilot/GCS is seen within ~0.25 s of vehicle time.
DEFAULT_STREAM_RATES_HZ: dict[str, float] = {
    "GLOBAL_POSITION_INT": 10.0,
    "ATTITUDE": 10.0,
    "VFR_HUD": 4.0,
    "HEARTBEAT": 4.0,
    "ADSB_VEHICLE": 10.0,
}


class LinkError(Exception):
    """The link could not be opened or used."""


class LinkTimeout(LinkError):
    """No autopilot heartbeat within the timeout."""


class Port(Protocol):
    """A byte transport. ``read`` waits at most ``timeout_s`` and may return b""."""

    def read(self, timeout_s: float) -> bytes: ...

    def write(self, data: bytes) -> None: ...

    def close(self) -> None: ...


class PymavlinkPort:
    """A :class:`Port` over pymavlink's transports (``mavutil.mavlink_connection(url)``).

    Only the byte transport is used (``recv``/``write``/``select``); parsing is the Link's.
    """

    def __init__(self, url: str) -> None:
        from pymavlink import mavutil

        try:
            self._conn = mavutil.mavlink_connection(
                url, source_system=1, source_component=COMPANION_COMPONENT, retries=0
            )
        except Exception as exc:  # pymavlink raises many kinds
            raise LinkError(f"cannot open {url!r}: {exc}") from exc
        self.url = url

    def read(self, timeout_s: float) -> bytes:
        if timeout_s > 0:
            self._conn.select(timeout_s)
        data = self._conn.recv(65536)
        if isinstance(data, str):
            data = data.encode("latin-1")
        return bytes(data or b"")

    def write(self, data: bytes) -> None:
        self._conn.write(data)

    def close(self) -> None:
        try:
            self._conn.close()
        except Exception:
            pass


class TcpPort:
    """A :class:`Port` for ``tcp:HOST:PORT`` (client). pymavlink's own TCP client spins on a
    closed connection unless it reconnects by itself; here EOF or a reset raises OSError so
    the Link closes the port and re-opens it (its reconnect policy)."""

    def __init__(self, url: str) -> None:
        import socket

        host, _, port = url[len("tcp:") :].rpartition(":")
        if not host or not port.isdigit():
            raise LinkError(f"bad TCP URL {url!r}: expected tcp:HOST:PORT")
        self.url = url
        try:
            self._sock = socket.create_connection((host, int(port)), timeout=2.0)
        except OSError as exc:
            raise LinkError(f"cannot connect to {url!r}: {exc}") from exc
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock.setblocking(False)

    def read(self, timeout_s: float) -> bytes:
        import select

        ready, _, _ = select.select([self._sock], [], [], max(timeout_s, 0.0))
        if not ready:
            return b""
        try:
            data = self._sock.recv(65536)
        except BlockingIOError:
            return b""
        if not data:
            raise ConnectionResetError(f"{self.url}: connection closed by the peer")
        return data

    def write(self, data: bytes) -> None:
        try:
            self._sock.sendall(data)
        except BlockingIOError:
            pass  # a full send buffer: drop this frame rather than block the loop

    def close(self) -> None:
        self._sock.close()


def open_port(url: str) -> Port:
    """Open a transport by URL: ``tcp:HOST:PORT`` here, the rest (udpin:/udpout:/tcpin:/serial
    device) through pymavlink's transports."""
    if url.startswith("tcp:"):
        return TcpPort(url)
    return PymavlinkPort(url)


@dataclass(frozen=True)
class LinkConfig:
    sysid: int = 1
    heartbeat_period_s: float = 1.0
    link_lost_s: float = 3.0
    reopen_s: float = 1.0
    rerequest_s: float = 2.0
    stream_rates_hz: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_STREAM_RATES_HZ))

    def __post_init__(self) -> None:
        if not 1 <= self.sysid <= 254:
            raise ValueError(f"LinkConfig.sysid must be in [1, 254], got {self.sysid}")
        gpi = self.stream_rates_hz.get("GLOBAL_POSITION_INT", 0.0)
        if gpi < 10.0:
            raise ValueError(f"GLOBAL_POSITION_INT must be requested at >= 10 Hz, got {gpi}")


class Link:
    """MAVLink 2 link to one autopilot (see the module docstring)."""

    def __init__(
        self,
        port_factory: Callable[[], Port],
        *,
        config: LinkConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
        wall_clock: Callable[[], float] = time.time,
        tlog=None,
        signing=None,
    ) -> None:
        self.config = config or LinkConfig()
        self._factory = port_factory
        self._clock = clock
        self._wall = wall_clock
        self.tlog = tlog
        self.counters: Counter[str] = Counter()
        self.signing = signing
        if signing is not None:
            signing.counters = self.counters  # its verdicts are link counters
        self.target_system: int | None = None
        self.target_component: int | None = None
        #: the autopilot's HEARTBEAT.autopilot (MAV_AUTOPILOT), from the heartbeat adopted
        self.autopilot_id: int | None = None
        self.connected = False
        self.home_received = False
        self._port: Port | None = None
        self._port_failed_at = -math.inf
        self._mav = mavlink.MAVLink(None, self.config.sysid, COMPANION_COMPONENT)
        self._mav.robust_parsing = True
        self._last_hb_rx = -math.inf
        self._last_hb_tx = -math.inf
        self._last_gpi_rx = -math.inf
        self._last_request = -math.inf
        self._open()

    # -- port ---------------------------------------------------------------------------------
    def _open(self) -> None:
        try:
            self._port = self._factory()
        except (OSError, LinkError) as exc:
            self._port = None
            self._port_failed_at = self._clock()
            self.counters["open_failed"] += 1
            self.last_error = str(exc)

    def _port_broken(self) -> None:
        self.counters["port_errors"] += 1
        if self._port is not None:
            self._port.close()
        self._port = None
        self._port_failed_at = self._clock()

    def close(self) -> None:
        if self._port is not None:
            self._port.close()
            self._port = None

    @property
    def sysid(self) -> int:
        return self._mav.srcSystem

    @property
    def clock(self) -> Callable[[], float]:
        """The link's (wall, monotonic) clock, for protocol timeouts run over this link."""
        return self._clock

    # -- sending ------------------------------------------------------------------------------
    def send(self, msg) -> bool:
        """Pack ``msg`` (MAVLink 2, our sysid/compid), write it and log it. False if no port."""
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        if self.signing is not None:
            buf = self.signing.sign(buf, COMPANION_LINK_ID)
        if self.tlog is not None:
            self.tlog.write(buf, self._wall())
        if self._port is None:
            self.counters["tx_dropped"] += 1
            return False
        try:
            self._port.write(buf)
        except OSError:
            self._port_broken()
            return False
        self.counters["tx"] += 1
        self.counters[f"tx.{msg.get_type()}"] += 1
        return True

    def send_heartbeat(self) -> None:
        self.send(encode.heartbeat())
        self._last_hb_tx = self._clock()

    def request_streams(self) -> None:
        """SET_MESSAGE_INTERVAL for every configured stream, and REQUEST_MESSAGE HOME_POSITION."""
        if self.target_system is None:
            return
        ts, tc = self.target_system, self.target_component
        for name, rate in self.config.stream_rates_hz.items():
            msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
            self.send(encode.set_message_interval(ts, tc, msg_id, rate))
        if not self.home_received:
            self.send(encode.request_message(ts, tc, mavlink.MAVLINK_MSG_ID_HOME_POSITION))
        self._last_request = self._clock()
        self.counters["stream_requests"] += 1

    # -- receiving ----------------------------------------------------------------------------
    def _accept(self, msg) -> bool:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            reason = getattr(msg, "reason", "")
            self.counters["unknown" if "unknown MAVLink message" in reason else "bad_data"] += 1
            return False
        if kind.startswith("UNKNOWN_"):  # a valid frame whose id the dialect does not know
            self.counters["unknown"] += 1
            return False
        if self.signing is not None:
            if self.signing.check(msg.get_msgbuf()) not in SIGNING_ACCEPTED:
                return False
        if self.target_system is None:
            if is_autopilot_heartbeat(msg):
                self._adopt(msg)
            else:
                self.counters["before_heartbeat"] += 1
                return False
        if msg.get_srcSystem() != self.target_system:
            self.counters["foreign"] += 1
            return False
        return True

    def _adopt(self, heartbeat) -> None:
        self.target_system = heartbeat.get_srcSystem()
        self.target_component = heartbeat.get_srcComponent()
        self.autopilot_id = int(heartbeat.autopilot)
        self._mav.srcSystem = self.target_system  # we are a component of the vehicle
        self.counters["identified"] += 1

    def poll(self, timeout_s: float = 0.0) -> list:
        """Read what is there (waiting at most ``timeout_s``); return the accepted messages.

        Also runs the housekeeping: heartbeat, link-loss detection, port re-opening and stream
        re-requests. Never raises on bad input.
        """
        now = self._clock()
        out = []
        if self._port is None and now - self._port_failed_at >= self.config.reopen_s:
            self._open()
        if self._port is not None:
            try:
                data = self._port.read(timeout_s)
            except OSError:
                self._port_broken()
                data = b""
            if data:
                self.counters["rx_bytes"] += len(data)
                msgs = self._mav.parse_buffer(data) or []
                now = self._clock()
                for msg in msgs:
                    if not self._accept(msg):
                        continue
                    self.counters["rx"] += 1
                    if self.tlog is not None:
                        self.tlog.write(msg.get_msgbuf(), self._wall())
                    self._observe(msg, now)
                    out.append(msg)
        self._housekeeping(self._clock())
        return out

    def receive(self, decoder: Decoder, timeout_s: float = 0.0) -> list[Decoded]:
        """:meth:`poll`, decoded: the typed values of the accepted messages, in order."""
        return [value for msg in self.poll(timeout_s) for value in decoder.decode(msg)]

    def _observe(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and is_autopilot_heartbeat(msg, self.target_system):
            self._last_hb_rx = now
            if not self.connected:
                self.connected = True
                if self.counters["connections"] > 0:
                    self.counters["reconnects"] += 1
                self.counters["connections"] += 1
                self.request_streams()
        elif kind == "GLOBAL_POSITION_INT":
            self._last_gpi_rx = now
        elif kind == "HOME_POSITION":
            self.home_received = True

    def _housekeeping(self, now: float) -> None:
        cfg = self.config
        if now - self._last_hb_tx >= cfg.heartbeat_period_s:
            self.send_heartbeat()
        if self.connected and now - self._last_hb_rx > cfg.link_lost_s:
            self.connected = False
            self.counters["link_lost"] += 1
        if self.connected and now - self._last_request >= cfg.rerequest_s:
            starved = now - self._last_gpi_rx > cfg.rerequest_s
            if starved or not self.home_received:
                self.request_streams()

    def wait_heartbeat(self, timeout_s: float, poll_s: float = 0.1) -> None:
        """Block until the autopilot's heartbeat is seen; :class:`LinkTimeout` after timeout."""
        start = self._clock()
        while not self.connected:
            if self._clock() - start > timeout_s:
                where = getattr(self._port, "url", "the link")
                raise LinkTimeout(f"no autopilot heartbeat on {where} within {timeout_s:g} s")
            self.poll(poll_s)


# -- start-up exchanges: one pump loop ----------------------------------------------------------
class Exchange(Protocol):
    """A conversation with the vehicle run by :func:`converse` (the transfer clients of
    :mod:`mission.transfer.protocol` are ones): messages to send at the start, for each message
    received and on every tick; ``finished`` once it is over (``raise_for_error`` then)."""

    @property
    def finished(self) -> bool: ...

    def start(self, now_s: float) -> list: ...

    def handle(self, msg, now_s: float) -> list: ...

    def tick(self, now_s: float) -> list: ...

    def raise_for_error(self) -> None: ...


def converse(
    link: Link,
    decoder: Decoder,
    exchange: Exchange,
    sink: Callable[[Decoded], None],
    *,
    poll_s: float,
    timeout_s: float | None = None,
    what: str = "the exchange",
) -> None:
    """Run ``exchange`` over ``link`` to its end: the one start-up pump loop. Every accepted
    message goes to the exchange and, decoded, to ``sink`` (so the state keeps flowing while we
    wait). LinkError if it is not over within ``timeout_s`` (None: the exchange ends itself)."""
    clock = link.clock
    start = clock()
    for msg in exchange.start(clock()):
        link.send(msg)
    while not exchange.finished:
        if timeout_s is not None and clock() - start > timeout_s:
            raise LinkError(f"{what} took over {timeout_s:g} s")
        for msg in link.poll(poll_s):
            for reply in exchange.handle(msg, clock()):
                link.send(reply)
            for value in decoder.decode(msg):
                sink(value)
        for reply in exchange.tick(clock()):
            link.send(reply)
    exchange.raise_for_error()


class HomeWait:
    """A :func:`converse` exchange over once the decoder knows the vehicle's home — with
    ``new``, a HOME_POSITION other than the one it held at the start; sends nothing."""

    def __init__(self, decoder: Decoder, *, new: bool = False) -> None:
        self._decoder = decoder
        self._old = decoder.home if new else None

    @property
    def finished(self) -> bool:
        home = self._decoder.home
        return home is not None and home is not self._old

    def start(self, now_s: float) -> list:
        return []

    def handle(self, msg, now_s: float) -> list:
        return []

    def tick(self, now_s: float) -> list:
        return []

    def raise_for_error(self) -> None:
        pass


def wait_home(link: Link, decoder: Decoder, sink, timeout_s: float) -> None:
    """Pump until HOME_POSITION has been seen (LinkError on timeout)."""
    try:
        converse(link, decoder, HomeWait(decoder), sink, poll_s=0.05, timeout_s=timeout_s)
    except LinkError:
        raise LinkError(f"no HOME_POSITION from the vehicle within {timeout_s:g} s") from None


class _ParamRead:
    """PARAM_REQUEST_READ each missing name every ``ask_s``; over when all answered, after
    ``timeout_s``, or ``settle_s`` after the last answer (a vehicle answers the ones it has at
    once and never answers the others)."""

    def __init__(
        self,
        link: Link,
        names,
        timeout_s: float,
        settle_s: float,
        ask_s: float = 0.5,
        bytewise: bool = False,
    ):
        self._link = link
        self._bytewise = bytewise
        self.names = tuple(names)
        self.got: dict[str, float] = {}
        self._timeout_s, self._settle_s, self._ask_s = timeout_s, settle_s, ask_s
        self._start = self._last_ask = self._last_answer = None
        self.finished = False

    def _ask(self, now_s: float) -> list:
        self._last_ask = now_s
        ts, tc = self._link.target_system, self._link.target_component
        return [
            encode.command(ParamRequest(name), ts, tc)
            for name in self.names
            if name not in self.got
        ]

    def _over(self, now_s: float) -> bool:
        if now_s - self._start >= self._timeout_s or len(self.got) >= len(self.names):
            return True
        return self._last_answer is not None and now_s - self._last_answer > self._settle_s

    def start(self, now_s: float) -> list:
        self._start = now_s
        self.finished = self._over(now_s)
        return [] if self.finished else self._ask(now_s)

    def handle(self, msg, now_s: float) -> list:
        if msg.get_type() == "PARAM_VALUE":
            value = decode_param_value(msg, self._bytewise)
            if value.name in self.names:
                self.got[value.name] = value.value
                self._last_answer = now_s
        return []

    def tick(self, now_s: float) -> list:
        self.finished = self._over(now_s)
        if self.finished or now_s - self._last_ask < self._ask_s:
            return []
        return self._ask(now_s)

    def raise_for_error(self) -> None:
        pass


def read_params(
    link: Link,
    decoder: Decoder,
    names: tuple[str, ...],
    sink,
    timeout_s: float = 1.5,
    settle_s: float = 0.4,
    bytewise: bool = False,
) -> dict[str, float]:
    """The values of the parameters ``names`` the vehicle answered (PARAM_REQUEST_READ each;
    see :class:`_ParamRead` for when it stops). Missing ones are absent (the caller keeps
    defaults). ``bytewise``: the vehicle sends integer parameters bytewise (PX4)."""
    reader = _ParamRead(link, names, timeout_s, settle_s, bytewise=bytewise)
    converse(link, decoder, reader, sink, poll_s=0.05)
    return reader.got


def download(link: Link, decoder: Decoder, mission_type: int, sink, timeout_s: float = 30.0):
    """Download the vehicle's items of ``mission_type`` (a :class:`mission.items.Mission`) with
    the mission package's DownloadClient over our link (in the tlog, with our identity); raises
    the transfer's typed errors (MissionTimeout, MissionRejected) or LinkError on timeout."""
    from mission.transfer.protocol import DownloadClient

    client = DownloadClient(
        mission_type,
        link.target_system,
        link.target_component,
        own_system=link.sysid,
        own_component=COMPANION_COMPONENT,
    )
    what = f"mission download (type {mission_type})"
    converse(link, decoder, client, sink, poll_s=0.02, timeout_s=timeout_s, what=what)
    return client.mission
