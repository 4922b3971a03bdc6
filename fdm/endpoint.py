"""MAVLink I/O for the SITL: the only module in ``fdm`` that touches sockets.

Inputs: endpoint URLs (``tcpin:HOST:PORT``, ``tcp:HOST:PORT`` (client), ``udpin:HOST:PORT``
(``udp:`` is an alias), ``udpout:HOST:PORT``) and outgoing pymavlink messages. Outputs: decoded
incoming messages, each tagged with the :class:`Link` (endpoint + peer) it came from, so
replies (COMMAND_ACK, mission protocol, PARAM_VALUE) can go back on that link only, as
ArduPilot answers on the channel a request arrived on. Rate: polled by the sim loop; every
call is non-blocking. State: sockets, per-peer receive buffers, counters.

Decoding is a resynchronising MAVLink 1/2 framer in front of pymavlink's decoder: bytes before a
start marker are garbage, a frame whose CRC fails is dropped and the search restarts one byte
later (as the C library does), a frame with an unknown message id is skipped whole, and a UDP
datagram that ends mid-frame is a truncated frame. All of these are counted in
:attr:`FrameStats` and never raise. A TCP client that stops reading gets its output dropped
once its queue exceeds a bound; the simulation never blocks on a socket.

Signing (:meth:`EndpointSet.use_signing`, one :class:`mission.signing.Signing` shared by every
endpoint, as ArduPilot shares one key and one stream table across its channels): every frame
sent is signed with the endpoint's index as link id (ArduPilot uses the channel number); every
frame received is verified before it is returned — unsigned frames (except the Signing's
allowed message ids, RADIO_STATUS and RADIO by default), bad signatures, replays and stale new
streams are dropped and counted in the Signing's counters. An endpoint marked open
(``open_urls``) is ArduPilot's USB channel 0: it passes unsigned and badly signed frames too
(counted ``signing_open_link``) while still signing what it sends. With no key (or after an
all-zero SETUP_SIGNING) everything passes and goes out unsigned.
"""

from __future__ import annotations

import errno
import socket
import struct
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.signing import ACCEPTED as SIGNING_ACCEPTED

__all__ = [
    "EndpointSpec",
    "parse_endpoint_url",
    "FrameStats",
    "MavlinkFramer",
    "MavlinkEncoder",
    "Link",
    "EndpointSet",
    "open_endpoint",
]

_V1, _V2 = 0xFE, 0xFD
_KINDS = {"tcpin": "tcpin", "tcp": "tcp", "udpin": "udpin", "udp": "udpin", "udpout": "udpout"}
_MAX_TCP_QUEUE_BYTES = 1 << 20
_MAX_UDP_PEERS = 8


@dataclass(frozen=True)
class EndpointSpec:
    """A parsed endpoint URL. ``kind`` is one of tcpin, tcp, udpin, udpout."""

    kind: str
    host: str
    port: int

    @property
    def url(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_endpoint_url(url: str) -> EndpointSpec:
    """``KIND:HOST:PORT`` (``KIND://HOST:PORT`` also accepted) -> :class:`EndpointSpec`."""
    text = url.strip().replace("://", ":")
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"--mavlink {url!r}: expected KIND:HOST:PORT, e.g. tcpin:127.0.0.1:5760")
    kind, host, port_text = parts
    if kind.lower() not in _KINDS:
        raise ValueError(
            f"--mavlink {url!r}: unknown kind {kind!r} (use tcpin, tcp, udpin, udp, udpout)"
        )
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"--mavlink {url!r}: port {port_text!r} is not a number") from None
    kind = _KINDS[kind.lower()]
    if not 0 <= port <= 65535 or (port == 0 and kind in ("udpout", "tcp")):
        raise ValueError(f"--mavlink {url!r}: port {port} out of range")
    if not host:
        raise ValueError(f"--mavlink {url!r}: empty host")
    return EndpointSpec(kind, host, port)


@dataclass
class FrameStats:
    """Receive counters (cumulative). ``garbage_bytes`` are bytes outside any frame."""

    messages: int = 0
    garbage_bytes: int = 0
    bad_crc: int = 0
    bad_frames: int = 0
    unknown_id: int = 0
    truncated: int = 0

    def add(self, other: FrameStats) -> None:
        for name in self.__dataclass_fields__:
            setattr(self, name, getattr(self, name) + getattr(other, name))

    @property
    def dropped(self) -> int:
        return self.bad_crc + self.bad_frames + self.unknown_id + self.truncated

    def as_dict(self) -> dict[str, int]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


class MavlinkFramer:
    """Bytes -> decoded pymavlink messages, resynchronising on any damage. One per peer."""

    def __init__(self, stats: FrameStats | None = None) -> None:
        self._buf = bytearray()
        self._mav = mavlink.MAVLink(None)
        self._mav.robust_parsing = True
        self.stats = stats if stats is not None else FrameStats()

    def feed(self, data: bytes, end_of_datagram: bool = False) -> list:
        """Add bytes; return the complete, valid messages now available. With
        ``end_of_datagram`` a partial frame left over is dropped (UDP carries whole frames)."""
        buf = self._buf
        buf += data
        out = []
        pos = 0
        n = len(buf)
        stats = self.stats
        while pos < n:
            start = _next_marker(buf, pos)
            if start < 0:
                stats.garbage_bytes += n - pos
                pos = n
                break
            if start > pos:
                stats.garbage_bytes += start - pos
                pos = start
            total, msgid, ok = _frame_at(buf, pos, n)
            if total == 0:  # not enough bytes for a header
                break
            if total < 0:  # impossible header
                stats.bad_frames += 1
                pos += 1
                continue
            if n - pos < total:
                # incomplete: wait for the rest, unless a complete valid frame already starts
                # inside it (the pending "frame" was a damaged start marker)
                skip = _complete_frame_inside(buf, pos, n)
                if skip < 0:
                    break
                stats.bad_frames += 1
                pos = skip
                continue
            if msgid not in mavlink.mavlink_map:
                stats.unknown_id += 1
                pos += total
                continue
            if not ok:
                stats.bad_crc += 1
                pos += 1
                continue
            try:
                msg = self._mav.decode(bytearray(buf[pos : pos + total]))
            except Exception:  # noqa: BLE001 - any decoder failure is a bad frame
                stats.bad_frames += 1
                pos += 1
                continue
            stats.messages += 1
            out.append(msg)
            pos += total
        del buf[:pos]
        if end_of_datagram and buf:
            stats.truncated += 1
            buf.clear()
        return out


def _next_marker(buf: bytearray, pos: int) -> int:
    i1 = buf.find(_V2, pos)
    i2 = buf.find(_V1, pos)
    return i1 if i2 < 0 else (i2 if i1 < 0 else min(i1, i2))


def _frame_at(buf: bytearray, pos: int, n: int) -> tuple[int, int, bool]:
    """(total length, msgid, CRC ok) of the frame starting at ``pos``; total 0 when the
    header is incomplete, -1 when it is impossible; CRC is only checked when complete and
    the id is known."""
    v2 = buf[pos] == _V2
    header_len = 10 if v2 else 6
    if n - pos < header_len:
        return 0, -1, False
    payload_len = buf[pos + 1]
    if v2:
        incompat = buf[pos + 2]
        if incompat & ~0x01:
            return -1, -1, False
        msgid = buf[pos + 7] | (buf[pos + 8] << 8) | (buf[pos + 9] << 16)
        total = header_len + payload_len + 2 + (13 if incompat & 0x01 else 0)
    else:
        msgid = buf[pos + 5]
        total = header_len + payload_len + 2
    msg_class = mavlink.mavlink_map.get(msgid)
    if n - pos < total or msg_class is None:
        return total, msgid, False
    crc_end = pos + header_len + payload_len
    crc = mavlink.x25crc(buf[pos + 1 : crc_end])
    crc.accumulate(struct.pack("B", msg_class.crc_extra))
    return total, msgid, crc.crc == (buf[crc_end] | (buf[crc_end + 1] << 8))


def _complete_frame_inside(buf: bytearray, pos: int, n: int) -> int:
    """Start of the first complete, CRC-valid frame after ``pos``, or -1."""
    cand = _next_marker(buf, pos + 1)
    while cand >= 0:
        total, msgid, ok = _frame_at(buf, cand, n)
        if total > 0 and ok and n - cand >= total:
            return cand
        cand = _next_marker(buf, cand + 1)
    return -1


class MavlinkEncoder:
    """pymavlink message -> MAVLink 2 bytes from (system, component); one sequence counter."""

    def __init__(self, system_id: int = 1, component_id: int = mavlink.MAV_COMP_ID_AUTOPILOT1):
        self._mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)

    @property
    def system_id(self) -> int:
        return self._mav.srcSystem

    @system_id.setter
    def system_id(self, value: int) -> None:
        self._mav.srcSystem = int(value)

    @property
    def component_id(self) -> int:
        return self._mav.srcComponent

    def pack(self, msg) -> bytes:
        data = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) & 0xFF
        return data


@dataclass(eq=False)
class Link:
    """Where a message came from: an endpoint and (for UDP/TCP servers) the peer."""

    endpoint: _Endpoint
    peer: object = None

    def send(self, data: bytes) -> None:
        self.endpoint.send_to(self.peer, data)


def _nonblocking_udp() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    return sock


class _Endpoint:
    spec: EndpointSpec
    stats: FrameStats
    signing = None  # a mission.signing.Signing shared by the EndpointSet, or None
    link_id = 0
    open_link = False  # passes unsigned frames (ArduPilot's USB channel)

    def _verified(self, link: Link, msgs: list, out: list) -> None:
        """Append (link, msg) to ``out`` for every msg that passes the signing check."""
        signing = self.signing
        for msg in msgs:
            if signing is not None and (
                signing.check(msg.get_msgbuf(), open_link=self.open_link) not in SIGNING_ACCEPTED
            ):
                continue
            out.append((link, msg))

    def _outgoing(self, data: bytes) -> bytes:
        if self.signing is None or not self.signing.enabled:
            return data
        return self.signing.sign(data, self.link_id)

    def poll(self) -> list[tuple[Link, object]]:  # pragma: no cover - interface
        raise NotImplementedError

    def broadcast(self, data: bytes) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def links(self) -> list[Link]:  # pragma: no cover - interface
        """The links a broadcast goes to now."""
        raise NotImplementedError

    def send_to(self, peer, data: bytes) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    @property
    def url(self) -> str:
        return self.spec.url


class _UdpEndpoint(_Endpoint):
    """udpin (bind, answer whoever sent) or udpout (send to a fixed address, read replies)."""

    def __init__(self, spec: EndpointSpec) -> None:
        self.stats = FrameStats()
        self.send_errors = 0
        self._sock = _nonblocking_udp()
        self._peers: dict[tuple, tuple[Link, MavlinkFramer]] = {}
        if spec.kind == "udpin":
            self._sock.bind((spec.host, spec.port))
            self.spec = EndpointSpec(spec.kind, spec.host, self._sock.getsockname()[1])
            self._targets: list[tuple] = []
        else:
            self.spec = spec
            self._targets = [(spec.host, spec.port)]

    def _peer(self, addr) -> tuple[Link, MavlinkFramer]:
        entry = self._peers.get(addr)
        if entry is None:
            if len(self._peers) >= 4 * _MAX_UDP_PEERS:
                self._peers.clear()
            entry = (Link(self, addr), MavlinkFramer(self.stats))
            self._peers[addr] = entry
            if self.spec.kind == "udpin" and addr not in self._targets:
                self._targets.append(addr)
                del self._targets[:-_MAX_UDP_PEERS]
        return entry

    def poll(self) -> list[tuple[Link, object]]:
        out = []
        while True:
            try:
                data, addr = self._sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable reported on a later call
                continue
            link, framer = self._peer(addr)
            self._verified(link, framer.feed(data, end_of_datagram=True), out)
        return out

    def broadcast(self, data: bytes) -> None:
        for addr in self._targets:
            self.send_to(addr, data)

    def links(self) -> list[Link]:
        return [self._peer(addr)[0] for addr in self._targets]

    def send_to(self, peer, data: bytes) -> None:
        try:
            self._sock.sendto(self._outgoing(data), peer)
        except OSError:
            self.send_errors += 1

    def close(self) -> None:
        self._sock.close()


class _TcpClient:
    def __init__(self, sock: socket.socket, stats: FrameStats, endpoint: _Endpoint) -> None:
        self.sock = sock
        self.framer = MavlinkFramer(stats)
        self.out = bytearray()
        self.link = Link(endpoint, self)
        self.alive = True

    def flush(self) -> None:
        while self.out and self.alive:
            try:
                sent = self.sock.send(self.out)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self.alive = False
                return
            del self.out[:sent]


class _TcpEndpoint(_Endpoint):
    """tcpin (listen, any number of clients) or tcp (connect out, reconnect when lost)."""

    def __init__(self, spec: EndpointSpec) -> None:
        self.stats = FrameStats()
        self.dropped_bytes = 0
        self._clients: list[_TcpClient] = []
        self._listener: socket.socket | None = None
        if spec.kind == "tcpin":
            lst = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            lst.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            lst.bind((spec.host, spec.port))
            lst.listen(8)
            lst.setblocking(False)
            self._listener = lst
            self.spec = EndpointSpec(spec.kind, spec.host, lst.getsockname()[1])
        else:
            self.spec = spec

    @property
    def client_count(self) -> int:
        return len(self._clients)

    def _connect_out(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setblocking(False)
        err = sock.connect_ex((self.spec.host, self.spec.port))
        if err not in (0, errno.EINPROGRESS, errno.EWOULDBLOCK):
            sock.close()
            return
        self._clients.append(_TcpClient(sock, self.stats, self))

    def poll(self) -> list[tuple[Link, object]]:
        if self._listener is not None:
            while True:
                try:
                    sock, _ = self._listener.accept()
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                sock.setblocking(False)
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self._clients.append(_TcpClient(sock, self.stats, self))
        elif not self._clients:
            self._connect_out()
        out = []
        for client in self._clients:
            while client.alive:
                try:
                    data = client.sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    client.alive = False
                    break
                if not data:
                    client.alive = False
                    break
                self._verified(client.link, client.framer.feed(data), out)
            client.flush()
        self._reap()
        return out

    def _reap(self) -> None:
        dead = [c for c in self._clients if not c.alive]
        for client in dead:
            client.sock.close()
            self._clients.remove(client)

    def broadcast(self, data: bytes) -> None:
        for client in self._clients:
            self.send_to(client, data)

    def links(self) -> list[Link]:
        return [client.link for client in self._clients if client.alive]

    def send_to(self, peer, data: bytes) -> None:
        client: _TcpClient = peer
        if not client.alive:
            return
        data = self._outgoing(data)
        if len(client.out) + len(data) > _MAX_TCP_QUEUE_BYTES:
            self.dropped_bytes += len(data)
            return
        client.out += data
        client.flush()

    def close(self) -> None:
        for client in self._clients:
            client.flush()
            client.sock.close()
        self._clients.clear()
        if self._listener is not None:
            self._listener.close()


def open_endpoint(spec: EndpointSpec) -> _Endpoint:
    """Open one endpoint (binding/listening now). Raises OSError if the address is taken."""
    if spec.kind in ("udpin", "udpout"):
        return _UdpEndpoint(spec)
    return _TcpEndpoint(spec)


@dataclass
class EndpointSet:
    """All of the vehicle's endpoints: poll them together, broadcast telemetry to all."""

    endpoints: list = field(default_factory=list)
    _asked: list = field(default_factory=list)  # the specs as asked (port 0 before binding)

    @classmethod
    def open(cls, urls: list[str]) -> EndpointSet:
        specs = [parse_endpoint_url(url) for url in urls]
        opened: list = []
        try:
            for spec in specs:
                opened.append(open_endpoint(spec))
        except OSError:
            for endpoint in opened:
                endpoint.close()
            raise
        return cls(opened, specs)

    @property
    def urls(self) -> list[str]:
        return [endpoint.url for endpoint in self.endpoints]

    def use_signing(self, signing, open_urls=()) -> None:
        """Sign and verify on every endpoint with ``signing`` (None: off); link id = the
        endpoint's index. ``open_urls``: endpoints (as given to :meth:`open`, or as opened)
        that pass unsigned frames. ValueError names a URL that is none of ours."""
        opened = {}
        for index, endpoint in enumerate(self.endpoints):
            opened[endpoint.spec] = index
            opened.setdefault(self._asked[index] if self._asked else endpoint.spec, index)
        open_set = set()
        for url in open_urls:
            spec = parse_endpoint_url(url)
            if spec not in opened:
                raise ValueError(
                    f"--allow-unsigned {url!r}: not one of the endpoints ({', '.join(self.urls)})"
                )
            open_set.add(opened[spec])
        for index, endpoint in enumerate(self.endpoints):
            endpoint.signing = signing
            endpoint.link_id = index
            endpoint.open_link = index in open_set

    @property
    def signing(self):
        return self.endpoints[0].signing if self.endpoints else None

    def poll(self) -> list[tuple[Link, object]]:
        out = []
        for endpoint in self.endpoints:
            out.extend(endpoint.poll())
        return out

    def broadcast(self, data: bytes) -> None:
        for endpoint in self.endpoints:
            endpoint.broadcast(data)

    def links(self) -> list[Link]:
        """Every link a broadcast reaches now (one per UDP target / TCP client)."""
        out: list[Link] = []
        for endpoint in self.endpoints:
            out.extend(endpoint.links())
        return out

    def stats(self) -> FrameStats:
        total = FrameStats()
        for endpoint in self.endpoints:
            total.add(endpoint.stats)
        return total

    def close(self) -> None:
        for endpoint in self.endpoints:
            endpoint.close()
