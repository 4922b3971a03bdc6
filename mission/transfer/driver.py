"""Mission transfer over a pymavlink connection: the one place ``mission`` talks to a vehicle.

Inputs: a ``pymavlink.mavutil`` connection (UDP, TCP, serial...) to a vehicle, that vehicle's
system/component id, a clock. Outputs: ``upload(mission)``, ``download(mission_type) -> Mission``,
``clear(mission_type)``, which block until done and raise the typed errors of
:mod:`mission.transfer.errors`. State: none between calls (each call runs one state machine
from :mod:`mission.transfer.protocol`). Everything else the vehicle sends meanwhile (telemetry,
other systems, other targets) is read and ignored. (The only other socket in ``mission`` is
the test vehicle, :mod:`mission.transfer.loopback`.) A Ctrl-C during a transfer sends
MISSION_ACK OPERATION_CANCELLED before re-raising, so the vehicle does not stay busy.

MAVLink 2: pymavlink chooses v1 or v2 per process from the ``MAVLINK20`` environment variable
(read when a dialect is selected) and only switches a connection to v2 after receiving a v2
frame. Instead of touching the environment, :func:`use_mavlink2` swaps the connection's codec
(``conn.mav``) for the v2 ``ardupilotmega`` dialect's ``MAVLink`` with the same source ids and
sets ``conn.WIRE_PROTOCOL_VERSION = "2.0"`` — per connection, from the first byte sent (mission
types other than ``mission`` need the v2 ``mission_type`` extension field).
:func:`open_connection` does both.

Signing: :func:`use_signing` (or ``open_connection(..., signing=...)``) puts a
:class:`mission.signing.Signing` on the connection's codec: every frame it sends is signed on
link id :data:`GCS_LINK_ID`, and every frame it decodes is checked by our verifier (signature
first, then the stream's timestamp) — pymavlink's own check, which records the timestamp
before it verifies the signature, is never used. A refused frame becomes BAD_DATA (reason
``signing: <verdict>``), which everything here skips.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.items import Mission
from mission.transfer.errors import MissionTransferError
from mission.transfer.protocol import ClearClient, DownloadClient, TransferTimeouts, UploadClient

__all__ = [
    "GCS_LINK_ID",
    "MissionTransfer",
    "open_connection",
    "use_mavlink2",
    "use_signing",
    "wait_vehicle_heartbeat",
    "request_home",
    "send_gcs_heartbeat",
    "NoHeartbeat",
    "NoHome",
]

#: ``progress(operation, done, total)``, called when the count of transferred items changes.
ProgressCallback = Callable[[str, int, int], None]

_GCS_TYPES = frozenset(
    {
        mavlink.MAV_TYPE_GCS,
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        mavlink.MAV_TYPE_ADSB,
        mavlink.MAV_TYPE_GIMBAL,
    }
)


class NoHeartbeat(MissionTransferError):
    """No vehicle HEARTBEAT within the timeout."""


class NoHome(MissionTransferError):
    """No HOME_POSITION from the vehicle within the timeout."""


def use_mavlink2(connection: object) -> None:
    """Make ``connection`` send and parse MAVLink 2 (ardupilotmega dialect), in place."""
    if isinstance(connection.mav, mavlink.MAVLink):  # already the v2 codec (maybe signing)
        connection.WIRE_PROTOCOL_VERSION = "2.0"
        return
    old = connection.mav
    mav = mavlink.MAVLink(
        connection, srcSystem=connection.source_system, srcComponent=connection.source_component
    )
    mav.robust_parsing = getattr(old, "robust_parsing", True)
    connection.mav = mav
    connection.WIRE_PROTOCOL_VERSION = "2.0"


#: Link id of the frames this tool signs (its one link; 0 is MAVProxy's default too, and the
#: stream is told apart by our system/component ids).
GCS_LINK_ID = 0


def use_signing(connection: object, signing) -> None:
    """Sign what ``connection`` sends and verify what it decodes with ``signing`` (a
    :class:`mission.signing.Signing`), in place; call after :func:`use_mavlink2`."""
    from mission.signing import ACCEPTED

    mav = connection.mav
    decode = mav.decode

    def checked_decode(msgbuf):
        msg = decode(msgbuf)
        verdict = signing.check(bytes(msgbuf))
        if verdict not in ACCEPTED:
            raise mavlink.MAVError(f"signing: {verdict}")
        return msg

    def signed_send(msg, force_mavlink1: bool = False) -> None:
        buf = msg.pack(mav, force_mavlink1=force_mavlink1)
        mav.seq = (mav.seq + 1) % 256
        mav.file.write(signing.sign(buf, GCS_LINK_ID))
        mav.total_packets_sent += 1

    mav.decode = checked_decode
    mav.send = signed_send


def open_connection(
    url: str, source_system: int = 255, source_component: int = 190, signing=None
) -> object:
    """``mavutil.mavlink_connection(url)`` speaking MAVLink 2 as ``source_system/component``,
    signed and verified with ``signing`` when given (:func:`use_signing`)."""
    from pymavlink import mavutil

    connection = mavutil.mavlink_connection(
        url, source_system=source_system, source_component=source_component
    )
    use_mavlink2(connection)
    if signing is not None:
        use_signing(connection, signing)
    return connection


def send_gcs_heartbeat(connection: object) -> None:
    connection.mav.send(
        mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
        )
    )


def wait_vehicle_heartbeat(
    connection: object,
    timeout_s: float,
    system_id: int | None = None,
    clock: Callable[[], float] = time.monotonic,
    gcs_heartbeat_s: float = 0.5,
    heartbeats: list | None = None,
) -> tuple[int, int]:
    """Wait for a vehicle HEARTBEAT (not a GCS / companion / gimbal); return (sysid, compid).

    Sends our own GCS HEARTBEAT every ``gcs_heartbeat_s`` meanwhile, so a vehicle that only
    answers known peers (UDP ``udpout:`` towards it) learns our address. The HEARTBEAT itself
    is appended to ``heartbeats`` when given (its ``autopilot`` says ArduPilot or PX4).
    """
    deadline = clock() + timeout_s
    next_beat = clock()
    while True:
        now = clock()
        if now >= next_beat:
            send_gcs_heartbeat(connection)
            next_beat = now + gcs_heartbeat_s
        if now >= deadline:
            who = f"system {system_id}" if system_id is not None else "any vehicle"
            raise NoHeartbeat(f"no HEARTBEAT from {who} within {timeout_s:g} s")
        wait = max(0.0, min(deadline, next_beat) - now)
        msg = connection.recv_match(type="HEARTBEAT", blocking=True, timeout=wait)
        if msg is None or msg.type in _GCS_TYPES:
            continue
        if system_id is not None and msg.get_srcSystem() != system_id:
            continue
        if heartbeats is not None:
            heartbeats.append(msg)
        return msg.get_srcSystem(), msg.get_srcComponent()


def request_home(
    connection: object,
    target_system: int,
    target_component: int,
    timeout_s: float = 5.0,
    clock: Callable[[], float] = time.monotonic,
    ask_s: float = 1.0,
) -> tuple[float, float, float]:
    """The vehicle's HOME_POSITION as (lat deg, lon deg, alt m AMSL), asked for with
    MAV_CMD_REQUEST_MESSAGE every ``ask_s``; :class:`NoHome` after ``timeout_s``. (PX4 keeps
    home only there: its mission has no home item.)"""
    deadline = clock() + timeout_s
    next_ask = clock()
    while True:
        now = clock()
        if now >= next_ask:
            connection.mav.send(
                mavlink.MAVLink_command_long_message(
                    target_system,
                    target_component,
                    mavlink.MAV_CMD_REQUEST_MESSAGE,
                    0,
                    mavlink.MAVLINK_MSG_ID_HOME_POSITION,
                    0,
                    0,
                    0,
                    0,
                    0,
                    0,
                )  # fmt: skip
            )
            next_ask = now + ask_s
        if now >= deadline:
            raise NoHome(f"no HOME_POSITION from system {target_system} within {timeout_s:g} s")
        wait = max(0.0, min(deadline, next_ask) - now)
        msg = connection.recv_match(type="HOME_POSITION", blocking=True, timeout=wait)
        if msg is not None and msg.get_srcSystem() == target_system:
            return msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3


class MissionTransfer:
    """Upload, download and clear over ``connection`` with ``target_system/component``.

    ``timeouts``: :class:`TransferTimeouts` (defaults: 1.5 s per step, 0.25 s per item,
    5 retries). ``progress``: optional callback. ``heartbeat_s``: if set, a GCS HEARTBEAT is
    sent at that period during transfers (a long transfer then keeps a GCS link alive).
    """

    def __init__(
        self,
        connection: object,
        target_system: int,
        target_component: int,
        clock: Callable[[], float] = time.monotonic,
        *,
        timeouts: TransferTimeouts | None = None,
        progress: ProgressCallback | None = None,
        heartbeat_s: float | None = None,
        poll_s: float = 0.05,
    ) -> None:
        use_mavlink2(connection)
        self.connection = connection
        self.target_system = int(target_system)
        self.target_component = int(target_component)
        self.clock = clock
        self.timeouts = timeouts or TransferTimeouts()
        self.progress = progress
        self.heartbeat_s = heartbeat_s
        self.poll_s = poll_s
        self.last_client: object | None = None

    def _ids(self) -> dict:
        return {
            "timeouts": self.timeouts,
            "own_system": self.connection.source_system,
            "own_component": self.connection.source_component,
        }

    def upload(self, mission: Mission) -> None:
        """Send ``mission`` (any mission_type); returns when the vehicle accepted it."""
        self._run(UploadClient(mission, self.target_system, self.target_component, **self._ids()))

    def download(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> Mission:
        """The vehicle's items of ``mission_type`` (for missions seq 0 is home)."""
        client = DownloadClient(
            mission_type, self.target_system, self.target_component, **self._ids()
        )
        self._run(client)
        assert client.mission is not None
        return client.mission

    def clear(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> None:
        """Delete the vehicle's items of ``mission_type``."""
        self._run(
            ClearClient(mission_type, self.target_system, self.target_component, **self._ids())
        )

    def _send(self, messages: list) -> None:
        for msg in messages:
            self.connection.mav.send(msg)

    def _run(self, client: object) -> None:
        self.last_client = client
        self._send(client.start(self.clock()))
        try:
            self._pump(client)
        except KeyboardInterrupt:
            self._send(client.cancel(self.clock()))  # tell the vehicle, then stop
            raise
        client.raise_for_error()

    def _pump(self, client: object) -> None:
        shown = None
        next_beat = self.clock()
        while not client.finished:
            now = self.clock()
            if self.heartbeat_s is not None and now >= next_beat:
                send_gcs_heartbeat(self.connection)
                next_beat = now + self.heartbeat_s
            wait = min(max(0.0, client.next_deadline_s - now), self.poll_s)
            msg = self.connection.recv_match(blocking=True, timeout=wait)
            while msg is not None and not client.finished:
                if msg.get_type() != "BAD_DATA":
                    self._send(client.handle(msg, self.clock()))
                msg = self.connection.recv_match(blocking=False)
            self._send(client.tick(self.clock()))
            progress = getattr(client, "progress", None)
            if self.progress is not None and progress is not None and progress != shown:
                shown = progress
                self.progress(client.operation, *progress)
