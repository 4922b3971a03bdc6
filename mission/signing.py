"""MAVLink 2 message signing: keys, signatures, timestamps and replay protection (pure code).

Shared by the companion's edge (:mod:`companion.link`), the SITL's endpoints
(:mod:`fdm.endpoint`) and the mission tool (:mod:`mission.transfer.driver`); no sockets, no
clock of its own (the wall clock is injected).

Keys (``--signing-key FILE``, :func:`load_key`): the file holds 64 hex digits (the 32-byte
key itself) or otherwise a passphrase, whose SHA-256 is the key — MAVProxy's ``signing setup
PASSPHRASE`` convention, so the same passphrase keys MAVProxy and Swerve alike. Surrounding
whitespace (the file's trailing newline) is not part of either. A missing, unreadable or empty
file, or an all-zero key (which SETUP_SIGNING reads as "signing off"), raises
:class:`SigningKeyError` naming the file and the reason.

Frames (the MAVLink 2 spec, "Message Signing"): a signed frame has bit 0 of its incompat
flags set and 13 bytes after the CRC: link id (1), timestamp (6, little-endian, units of
10 µs since 2015-01-01 00:00 UTC) and signature (6) — the first 6 bytes of
SHA-256(key + every byte of the frame before the signature). :func:`sign_frame` turns an
unsigned MAVLink 2 frame into a signed one (the flag is under the CRC, so the CRC is
recomputed).

:class:`Signing` is one party's signing state: the key, its local timestamp (never below the
injected wall clock, raised by every frame it signs and every timestamp it accepts, as the
spec's C library does) and the last accepted timestamp of every (system, component, link id)
stream. :meth:`Signing.check` decides whether an incoming frame may pass:

1. unsigned (or a MAVLink 1 frame, which cannot be signed): passes only if its message id is
   allowed unsigned (``allow_unsigned``, default RADIO_STATUS and RADIO as ArduPilot) or the
   caller marks the link open (ArduPilot's USB-channel exception);
2. the signature is verified **first**; a frame whose signature is wrong never touches the
   replay state (pymavlink 2.4.50 records the stream timestamp before comparing the
   signature, so one forged frame with a far-future timestamp locks the real sender out);
3. then the timestamp: on a known stream it must exceed the last accepted one (a replay is
   refused); a new stream's must be no more than one minute (6,000,000 units) behind the local
   timestamp (the spec's window); only now is it recorded.

Every verdict is counted in ``counters`` (``signing_<verdict>``; a caller may pass its own
Counter so they show up with its other counters).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = [
    "ACCEPTED",
    "DEFAULT_ALLOW_UNSIGNED",
    "KEY_BYTES",
    "MAVLINK_EPOCH_UNIX_S",
    "NEW_STREAM_WINDOW",
    "Signing",
    "SigningKeyError",
    "frame_signature",
    "key_from_text",
    "load_key",
    "mavlink_timestamp",
    "new_key",
    "parse_allow_unsigned",
    "passphrase_key",
    "sign_frame",
    "signature_fields",
    "write_key_file",
]

KEY_BYTES = 32
MAVLINK_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01 00:00:00 UTC
UNITS_PER_S = 100_000  # the timestamp counts 10 µs
NEW_STREAM_WINDOW = 60 * UNITS_PER_S  # a new stream may lag the local timestamp by 1 min
TIMESTAMP_MAX = (1 << 48) - 1
SIGNATURE_BLOCK = 13
_IFLAG_SIGNED = 0x01
_V2 = 0xFD

#: Messages ArduPilot accepts unsigned on a signed link (a radio injects them itself).
DEFAULT_ALLOW_UNSIGNED = frozenset(
    {mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO}
)

#: Verdicts that let a frame through (the others drop it).
ACCEPTED = frozenset({"ok", "unsigned_allowed", "open_link", "no_key"})


class SigningKeyError(ValueError):
    """A key file that cannot be used: ``file`` and ``reason`` say which and why."""

    def __init__(self, file: str, reason: str) -> None:
        super().__init__(f"--signing-key {file}: {reason}")
        self.file = file
        self.reason = reason


def passphrase_key(passphrase: str) -> bytes:
    """The key MAVProxy's ``signing setup PASSPHRASE`` derives: SHA-256 of the passphrase."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def key_from_text(text: str) -> bytes:
    """64 hex digits -> those 32 bytes; anything else non-empty -> :func:`passphrase_key`.
    Surrounding whitespace is ignored. ValueError for an empty text or an all-zero key."""
    text = text.strip()
    if not text:
        raise ValueError("empty (expected 64 hex digits or a passphrase)")
    key = None
    if len(text) == 2 * KEY_BYTES:
        try:
            key = bytes.fromhex(text)
        except ValueError:
            key = None
    if key is None:
        key = passphrase_key(text)
    if not any(key):
        raise ValueError("an all-zero key means 'signing off' in SETUP_SIGNING; not a key")
    return key


def load_key(path: str | os.PathLike) -> bytes:
    """The 32-byte key of ``--signing-key FILE``; :class:`SigningKeyError` names the file and
    the reason (missing, unreadable, not text, empty, all zeros)."""
    name = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise SigningKeyError(name, "no such file") from None
    except IsADirectoryError:
        raise SigningKeyError(name, "is a directory, not a key file") from None
    except OSError as exc:
        raise SigningKeyError(name, f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SigningKeyError(name, "not text (expected 64 hex digits or a passphrase)") from None
    try:
        return key_from_text(text)
    except ValueError as exc:
        raise SigningKeyError(name, str(exc)) from None


def new_key(random_bytes: Callable[[int], bytes] = os.urandom) -> bytes:
    """A fresh random 32-byte key (never all zeros)."""
    while True:
        key = bytes(random_bytes(KEY_BYTES))
        if len(key) == KEY_BYTES and any(key):
            return key


def write_key_file(path: str | os.PathLike, key: bytes) -> Path:
    """Write ``key`` as 64 hex digits + newline to ``path``, readable by its owner only."""
    path = Path(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, (key.hex() + "\n").encode("ascii"))
    finally:
        os.close(fd)
    return path


def parse_allow_unsigned(text: str | None) -> frozenset[int]:
    """``--allow-unsigned`` message list: comma-separated names (RADIO_STATUS) or ids (109);
    ``none`` (or empty) allows nothing; None gives :data:`DEFAULT_ALLOW_UNSIGNED`. ValueError
    names an unknown entry."""
    if text is None:
        return DEFAULT_ALLOW_UNSIGNED
    out: set[int] = set()
    for item in (part.strip() for part in text.split(",")):
        if not item or item.lower() == "none":
            continue
        out.add(message_id(item))
    return frozenset(out)


def message_id(item: str) -> int:
    """A message name (case-insensitive) or number -> its id in the dialect; ValueError."""
    if item.isdigit():
        msg_id = int(item)
        if msg_id not in mavlink.mavlink_map:
            raise ValueError(f"--allow-unsigned: unknown message id {msg_id}")
        return msg_id
    msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{item.upper()}", None)
    if not isinstance(msg_id, int):
        raise ValueError(f"--allow-unsigned: unknown message {item!r}")
    return msg_id


def mavlink_timestamp(unix_s: float) -> int:
    """UNIX seconds -> signing timestamp (10 µs units since 2015-01-01), clamped to 48 bits."""
    units = int((unix_s - MAVLINK_EPOCH_UNIX_S) * UNITS_PER_S)
    return min(max(units, 0), TIMESTAMP_MAX)


def frame_signature(key: bytes, frame_before_signature: bytes) -> bytes:
    """The 6-byte signature: SHA-256(key + frame up to and including the timestamp)[:6]."""
    return hashlib.sha256(bytes(key) + bytes(frame_before_signature)).digest()[:6]


def _crc(frame: bytes | bytearray, payload_end: int, msgid: int) -> int:
    crc = mavlink.x25crc(frame[1:payload_end])
    crc.accumulate(struct.pack("B", mavlink.mavlink_map[msgid].crc_extra))
    return crc.crc


def sign_frame(frame: bytes, key: bytes, link_id: int, timestamp: int) -> bytes:
    """One complete MAVLink 2 frame (signed or not) -> the same frame signed with ``key``,
    ``link_id`` and ``timestamp``. MAVLink 1 frames cannot be signed: returned unchanged."""
    if not frame or frame[0] != _V2:
        return bytes(frame)
    payload_end = 10 + frame[1]
    msgid = frame[7] | (frame[8] << 8) | (frame[9] << 16)
    out = bytearray(frame[:payload_end])
    out[2] |= _IFLAG_SIGNED
    out += struct.pack("<H", _crc(out, payload_end, msgid))
    out += struct.pack("<BQ", link_id & 0xFF, timestamp & TIMESTAMP_MAX)[:7]
    out += frame_signature(key, out)
    return bytes(out)


def signature_fields(frame: bytes) -> tuple[int, int, bytes] | None:
    """(link id, timestamp, signature) of a signed MAVLink 2 frame, or None if unsigned."""
    if len(frame) < 10 or frame[0] != _V2 or not frame[2] & _IFLAG_SIGNED:
        return None
    if len(frame) < 10 + frame[1] + 2 + SIGNATURE_BLOCK:
        return None
    block = frame[-SIGNATURE_BLOCK:]
    return block[0], int.from_bytes(block[1:7], "little"), bytes(block[7:])


class Signing:
    """One party's signing state (see the module docstring). ``key`` None: signing off —
    frames go out unsigned and every frame passes (verdict ``no_key``)."""

    def __init__(
        self,
        key: bytes | None,
        *,
        clock: Callable[[], float],
        allow_unsigned: Iterable[int] = DEFAULT_ALLOW_UNSIGNED,
        initial_timestamp: int = 0,
        counters: Counter | None = None,
    ) -> None:
        self._clock = clock
        self.allow_unsigned = frozenset(allow_unsigned)
        self.counters: Counter[str] = counters if counters is not None else Counter()
        self.streams: dict[tuple[int, int, int], int] = {}
        self._timestamp = 0
        self.key: bytes | None = None
        self.rekey(key, initial_timestamp)

    @property
    def enabled(self) -> bool:
        return self.key is not None

    def rekey(self, key: bytes | None, initial_timestamp: int = 0) -> None:
        """Use ``key`` from now on (None or all zeros: signing off); the local timestamp is
        raised to ``initial_timestamp`` (SETUP_SIGNING's)."""
        if key is not None:
            key = bytes(key)
            if len(key) != KEY_BYTES:
                raise ValueError(f"a signing key has {KEY_BYTES} bytes, got {len(key)}")
            if not any(key):
                key = None
        self.key = key
        self._timestamp = max(self._timestamp, min(int(initial_timestamp), TIMESTAMP_MAX))

    def local_timestamp(self) -> int:
        """max(wall clock, last signed, highest accepted) in signing units."""
        self._timestamp = max(self._timestamp, mavlink_timestamp(self._clock()))
        return self._timestamp

    def sign(self, frame: bytes, link_id: int) -> bytes:
        """``frame`` signed on ``link_id`` with a timestamp above every one used before."""
        if self.key is None:
            return bytes(frame)
        stamp = self.local_timestamp() + 1
        self._timestamp = stamp
        self.counters["signing_tx"] += 1
        return sign_frame(frame, self.key, link_id, stamp)

    def _count(self, verdict: str) -> str:
        self.counters[f"signing_{verdict}"] += 1
        return verdict

    def check(self, frame: bytes, *, open_link: bool = False) -> str:
        """The verdict on one complete incoming frame: ``ok``, ``unsigned_allowed``,
        ``open_link`` or ``no_key`` let it pass; ``unsigned``, ``bad_signature``, ``replay``
        and ``stale`` drop it. Counted in :attr:`counters`."""
        if self.key is None:
            return "no_key"
        frame = bytes(frame)
        fields = signature_fields(frame)
        msgid = _msgid(frame)
        if fields is None:
            if msgid in self.allow_unsigned:
                return self._count("unsigned_allowed")
            return self._count("open_link" if open_link else "unsigned")
        link_id, stamp, sig = fields
        if not hmac.compare_digest(frame_signature(self.key, frame[:-6]), sig):
            # the replay state is not touched: a forgery cannot move a stream's timestamp
            if msgid in self.allow_unsigned:
                return self._count("unsigned_allowed")
            return self._count("open_link" if open_link else "bad_signature")
        stream = (frame[5], frame[6], link_id)
        last = self.streams.get(stream)
        if last is not None and stamp <= last:
            return self._count("open_link" if open_link else "replay")
        if last is None and stamp + NEW_STREAM_WINDOW < self.local_timestamp():
            return self._count("open_link" if open_link else "stale")
        self.streams[stream] = stamp
        self._timestamp = max(self._timestamp, stamp)
        return self._count("ok")


def _msgid(frame: bytes) -> int:
    if len(frame) >= 10 and frame[0] == _V2:
        return frame[7] | (frame[8] << 8) | (frame[9] << 16)
    if len(frame) >= 6:
        return frame[5]
    return -1
