"""Test support for the security tests: a raw-UDP MAVLink peer that signs (or not) exactly
what it is told to, and keeps every frame it receives."""

from __future__ import annotations

import os
import socket
import time

from pymavlink.dialects.v20 import ardupilotmega as M

from fdm.endpoint import MavlinkFramer
from mission.signing import Signing, mavlink_timestamp, sign_frame

FAR_FUTURE = mavlink_timestamp(time.time() + 10 * 365 * 86400.0)


class Peer:
    """A UDP socket speaking MAVLink 2 as ``sysid/compid`` to ``target``; ``key`` signs."""

    def __init__(self, target, key=None, sysid=255, compid=190, link_id=0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.target = target
        self.mav = M.MAVLink(None, sysid, compid)
        self.signing = Signing(key, clock=time.time)
        self.link_id = link_id
        self.framer = MavlinkFramer()
        self.received: list = []

    def frame(self, msg, signed: bool = True) -> bytes:
        data = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return self.signing.sign(data, self.link_id) if signed else data

    def forged(self, msg, timestamp: int = FAR_FUTURE) -> bytes:
        """``msg`` on our stream with ``timestamp``, signed with a random (wrong) key."""
        return sign_frame(self.frame(msg, signed=False), os.urandom(32), self.link_id, timestamp)

    def send(self, msg, signed: bool = True) -> bytes:
        data = self.frame(msg, signed)
        self.sock.sendto(data, self.target)
        return data

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.target)

    def drain(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                break
            out.extend(self.framer.feed(data, end_of_datagram=True))
        self.received.extend(out)
        return out

    def collect(self, seconds: float) -> list:
        end = time.monotonic() + seconds
        out = []
        while time.monotonic() < end:
            out.extend(self.drain())
            time.sleep(0.01)
        return out

    def wait(self, predicate, timeout_s: float):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for msg in self.drain():
                if predicate(msg):
                    return msg
            time.sleep(0.01)
        return None

    def close(self) -> None:
        self.sock.close()


def mode_command(mode: int):
    return M.MAVLink_command_long_message(
        1, 1, M.MAV_CMD_DO_SET_MODE, 0, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, 0, 0, 0, 0, 0
    )


def acks(msgs, command: int | None = None) -> list[int]:
    return [
        m.result
        for m in msgs
        if m.get_type() == "COMMAND_ACK" and (command is None or m.command == command)
    ]


def write_key(path, text: str = "a shared secret passphrase") -> str:
    path.write_text(text + "\n")
    path.chmod(0o600)
    return str(path)
