"""GCS-side mission transfer state machines: upload, download and clear (no sockets, no clocks).

Inputs: decoded pymavlink v20 messages from the vehicle and the caller's time ``now_s``
(seconds, any monotonic origin). Outputs: lists of messages to send (already addressed to the
vehicle; the caller packs them with its own system/component id). State: ``state`` is one of
``"idle"``, ``"running"``, ``"done"``, ``"failed"``; on failure ``error`` holds the typed
exception (:class:`MissionRejected`, :class:`MissionTimeout`, :class:`MissionTransferError`).
Rate: event driven; call :meth:`tick` at or after ``next_deadline_s`` to run the retries.

Usage (what :mod:`mission.transfer.driver` does)::

    client = UploadClient(mission, target_system=1, target_component=1)
    send(client.start(now_s))
    while not client.finished:
        msg = receive(until=client.next_deadline_s)       # None on timeout
        if msg is not None:
            send(client.handle(msg, now_s))
        send(client.tick(now_s))
    client.raise_for_error()

Exchanges (MAVLink mission protocol, https://mavlink.io/en/services/mission.html):

- upload:   MISSION_COUNT -> (MISSION_REQUEST_INT | MISSION_REQUEST)(seq) -> MISSION_ITEM_INT ...
  -> MISSION_ACK. Requests for any seq < count are answered (out of order and repeated ones
  too) — the vehicle drives the order. A MAV_MISSION_INVALID_SEQUENCE ack is not final
  (ArduPilot keeps receiving after sending it); any other non-accepted ack is, with one
  exception: when the final ack is lost we re-send the last item, and ArduPilot, which has
  already finished, answers MAV_MISSION_ERROR ("not receiving"). That answer, only after such a
  re-send, makes us ask MISSION_REQUEST_LIST: a MISSION_COUNT equal to ours completes the
  upload, any other count fails it. (Our own MissionServer simply repeats the ACCEPTED ack.)
- download: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT(seq) -> MISSION_ITEM_INT
  ... -> MISSION_ACK(ACCEPTED) sent by us. Duplicated or stale items are ignored.
- clear:    MISSION_CLEAR_ALL -> MISSION_ACK.

Timeouts and retries (:class:`TransferTimeouts`, the MAVLink spec's recommended values):

- ``step_s`` = 1.5 s: waiting for MISSION_COUNT (download), for the first request / the next
  request / the final ack (upload), for the ack (clear). On expiry we re-send what we last sent:
  REQUEST_LIST, COUNT (before the first request), the last MISSION_ITEM_INT, CLEAR_ALL.
- ``item_s`` = 0.25 s: waiting for a MISSION_ITEM_INT after a MISSION_REQUEST_INT (download);
  on expiry we re-request the same seq. Each further retry doubles the wait, capped at
  ``step_s`` (0.25, 0.5, 1.0, 1.5, 1.5, 1.5 s: a short first retry for speed on a lossy
  link, longer ones so a stalled vehicle gets ~6 s before we give up).
- ``max_retries`` = 5 per step: the retry counter restarts whenever the vehicle answers; after
  the 5th unanswered retry the transfer fails with :class:`MissionTimeout` naming step and seq.
- Retry k (1-based) sends ``min(k + 1, max_copies)`` copies (default cap 3). Duplicates are
  harmless to the protocol (each side ignores what it already has) and make a lossy link
  survivable: at 20 % loss each way one request/answer round fails with p = 0.36, five single
  retries leave p^6 = 2e-3 per item (a 500-item download would fail more often than not),
  escalating copies leave p^15 = 2e-7.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.codec import item_to_message, message_to_item
from mission.items import Mission
from mission.transfer.errors import (
    MissionRejected,
    MissionTimeout,
    MissionTransferError,
    mission_type_name,
)

__all__ = ["TransferTimeouts", "UploadClient", "DownloadClient", "ClearClient"]

Message = object  # a pymavlink MAVLink_message

ACCEPTED = mavlink.MAV_MISSION_ACCEPTED


@dataclass(frozen=True)
class TransferTimeouts:
    """GCS-side timeouts in seconds and the retry budget (see the module docstring)."""

    step_s: float = 1.5
    item_s: float = 0.25
    max_retries: int = 5
    max_copies: int = 3

    def __post_init__(self) -> None:
        for name in ("step_s", "item_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TransferTimeouts.{name} must be > 0, got {getattr(self, name)}")
        if self.max_retries < 0:
            raise ValueError(f"TransferTimeouts.max_retries must be >= 0, got {self.max_retries}")
        if self.max_copies < 1:
            raise ValueError(f"TransferTimeouts.max_copies must be >= 1, got {self.max_copies}")


class _Client:
    """Shared bookkeeping: addressing, filtering, deadline, retries, final state."""

    operation = "transfer"

    def __init__(
        self,
        mission_type: int,
        target_system: int,
        target_component: int,
        *,
        timeouts: TransferTimeouts | None = None,
        own_system: int | None = None,
        own_component: int | None = None,
    ) -> None:
        self.mission_type = int(mission_type)
        self.target_system = int(target_system)
        self.target_component = int(target_component)
        self.timeouts = timeouts or TransferTimeouts()
        self.own_system = own_system
        self.own_component = own_component
        self.state = "idle"
        self.error: MissionTransferError | None = None
        self.next_deadline_s = float("inf")
        self.retries_total = 0
        self.ignored = 0
        self._retries = 0
        self._step = ""
        self._seq: int | None = None
        self._resend: Callable[[], Message] | None = None
        self._waiting_since_s = 0.0

    # -- status ---------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        return self.state in ("done", "failed")

    def raise_for_error(self) -> None:
        if self.error is not None:
            raise self.error

    # -- plumbing for subclasses ----------------------------------------------------------
    def _relevant(self, msg: Message) -> bool:
        """From our vehicle, addressed to us (if we know who we are), of our mission type."""
        if self.state != "running":
            return False
        if msg.get_srcSystem() != self.target_system:
            return False
        if self.target_component not in (0, msg.get_srcComponent()):
            return False
        target = getattr(msg, "target_system", None)
        if self.own_system is not None and target not in (None, 0, self.own_system):
            return False
        target_comp = getattr(msg, "target_component", None)
        if self.own_component is not None and target_comp not in (None, 0, self.own_component):
            return False
        mtype = getattr(msg, "mission_type", None)
        if mtype is not None and self.mission_type != mavlink.MAV_MISSION_TYPE_ALL:
            return mtype == self.mission_type
        return True

    def _wait(
        self,
        now_s: float,
        timeout_s: float,
        step: str,
        seq: int | None,
        resend: Callable[[], Message],
    ) -> None:
        """Expect an answer within ``timeout_s``; the peer answered, so the retries restart."""
        self._retries = 0
        self._step, self._seq, self._resend = step, seq, resend
        self._timeout_s = timeout_s
        self._waiting_since_s = now_s
        self.next_deadline_s = now_s + timeout_s

    def _finish(self, error: MissionTransferError | None = None) -> None:
        self.state = "failed" if error is not None else "done"
        self.error = error
        self.next_deadline_s = float("inf")

    def _rejected(self, result: int) -> None:
        """The vehicle's MISSION_ACK ``result`` (not ACCEPTED) ends the transfer."""
        self._finish(
            MissionRejected(result, operation=self.operation, mission_type=self.mission_type)
        )

    def _ack(self, result: int) -> Message:
        return mavlink.MAVLink_mission_ack_message(
            self.target_system, self.target_component, result, self.mission_type
        )

    def tick(self, now_s: float) -> list[Message]:
        """Run the timeout: re-send (with escalating copies) or fail with MissionTimeout."""
        if self.state != "running" or now_s < self.next_deadline_s:
            return []
        if self._retries >= self.timeouts.max_retries:
            self._finish(
                MissionTimeout(
                    f"{mission_type_name(self.mission_type)} {self.operation}",
                    self._step,
                    self._seq,
                    self._retries,
                    now_s - self._waiting_since_s,
                )
            )
            return []
        self._retries += 1
        self.retries_total += 1
        cap = max(self._timeout_s, self.timeouts.step_s)
        self.next_deadline_s = now_s + min(self._timeout_s * 2**self._retries, cap)
        copies = min(self._retries + 1, self.timeouts.max_copies)
        return [self._resend() for _ in range(copies)]

    def cancel(self, now_s: float) -> list[Message]:
        """Abort: tell the vehicle (MISSION_ACK OPERATION_CANCELLED) and fail locally."""
        if self.finished:
            return []
        self._finish(MissionTransferError(f"{self.operation} cancelled by the caller"))
        return [self._ack(mavlink.MAV_MISSION_OPERATION_CANCELLED)]


class UploadClient(_Client):
    """Send ``mission`` to the vehicle. ``progress`` = (distinct items sent, total)."""

    operation = "upload"

    def __init__(
        self,
        mission: Mission,
        target_system: int,
        target_component: int,
        *,
        timeouts: TransferTimeouts | None = None,
        own_system: int | None = None,
        own_component: int | None = None,
    ) -> None:
        super().__init__(
            mission.mission_type,
            target_system,
            target_component,
            timeouts=timeouts,
            own_system=own_system,
            own_component=own_component,
        )
        self.mission = mission
        self._sent: set[int] = set()
        self.invalid_sequence_acks = 0
        self._final_resent = False  # we re-sent the last item after waiting for the final ack
        self.confirming = False  # asking MISSION_REQUEST_LIST whether the vehicle has it all

    @property
    def progress(self) -> tuple[int, int]:
        return len(self._sent), len(self.mission)

    def _count(self) -> Message:
        return mavlink.MAVLink_mission_count_message(
            self.target_system, self.target_component, len(self.mission), self.mission_type
        )

    def _item(self, seq: int) -> Message:
        return item_to_message(self.mission.items[seq], self.target_system, self.target_component)

    def start(self, now_s: float) -> list[Message]:
        self.state = "running"
        self._wait(now_s, self.timeouts.step_s, "MISSION_COUNT", None, self._count)
        return [self._count()]

    def _request_list(self) -> Message:
        return mavlink.MAVLink_mission_request_list_message(
            self.target_system, self.target_component, self.mission_type
        )

    def tick(self, now_s: float) -> list[Message]:
        out = super().tick(now_s)
        if out and self._step == "MISSION_ITEM_INT" and self._seq == len(self.mission) - 1:
            self._final_resent = True
        return out

    def _confirm(self, now_s: float) -> list[Message]:
        """The final ack was lost and the vehicle says it is not receiving: count its items."""
        self.confirming = True
        self._wait(now_s, self.timeouts.step_s, "MISSION_REQUEST_LIST", None, self._request_list)
        return [self._request_list()]

    def handle(self, msg: Message, now_s: float) -> list[Message]:
        if not self._relevant(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            if not self.confirming:
                self.ignored += 1
            elif int(msg.count) == len(self.mission):
                self._finish()
            else:
                self._finish(
                    MissionTransferError(
                        f"upload: the final ack was lost and the vehicle now holds "
                        f"{int(msg.count)} items, not {len(self.mission)}"
                    )
                )
            return []
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = int(msg.seq)
            if seq >= len(self.mission):
                self.ignored += 1
                return []
            self.confirming = False  # still receiving after all
            self._sent.add(seq)
            self._wait(
                now_s, self.timeouts.step_s, "MISSION_ITEM_INT", seq, lambda: self._item(seq)
            )
            return [self._item(seq)]
        if kind == "MISSION_ACK":
            result = int(msg.type)
            if result == ACCEPTED:
                if not self.mission or len(self.mission) - 1 in self._sent:
                    self._finish()
                elif not self._sent:
                    self.ignored += 1  # a stale ack from an earlier exchange
                else:
                    self._finish(
                        MissionTransferError(
                            f"upload: vehicle accepted after requesting only {len(self._sent)} of "
                            f"{len(self.mission)} items"
                        )
                    )
            elif result == mavlink.MAV_MISSION_INVALID_SEQUENCE:
                self.invalid_sequence_acks += 1  # not final: the vehicle re-requests
            elif result == mavlink.MAV_MISSION_ERROR and self._final_resent:
                # ArduPilot: "not receiving" -> it may be done (one answer per re-sent copy)
                return [] if self.confirming else self._confirm(now_s)
            else:
                self._rejected(result)
            return []
        self.ignored += 1
        return []


class DownloadClient(_Client):
    """Fetch the vehicle's items of ``mission_type``; ``mission`` is set when done."""

    operation = "download"

    def __init__(
        self,
        mission_type: int,
        target_system: int,
        target_component: int,
        *,
        timeouts: TransferTimeouts | None = None,
        own_system: int | None = None,
        own_component: int | None = None,
    ) -> None:
        super().__init__(
            mission_type,
            target_system,
            target_component,
            timeouts=timeouts,
            own_system=own_system,
            own_component=own_component,
        )
        self.count: int | None = None
        self.items: list = []
        self.mission: Mission | None = None
        self.duplicates = 0

    @property
    def progress(self) -> tuple[int, int]:
        return len(self.items), self.count or 0

    def _request_list(self) -> Message:
        return mavlink.MAVLink_mission_request_list_message(
            self.target_system, self.target_component, self.mission_type
        )

    def _request(self, seq: int) -> Message:
        return mavlink.MAVLink_mission_request_int_message(
            self.target_system, self.target_component, seq, self.mission_type
        )

    def start(self, now_s: float) -> list[Message]:
        self.state = "running"
        self._wait(now_s, self.timeouts.step_s, "MISSION_REQUEST_LIST", None, self._request_list)
        return [self._request_list()]

    def _next(self, now_s: float) -> list[Message]:
        seq = len(self.items)
        if seq == self.count:
            self.mission = Mission(tuple(self.items), self.mission_type)
            self._finish()
            return [self._ack(ACCEPTED)]
        self._wait(
            now_s, self.timeouts.item_s, "MISSION_REQUEST_INT", seq, lambda: self._request(seq)
        )
        return [self._request(seq)]

    def handle(self, msg: Message, now_s: float) -> list[Message]:
        if not self._relevant(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            if self.count is not None:
                self.duplicates += 1
                return []
            self.count = int(msg.count)
            return self._next(now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            if self.count is None or int(msg.seq) != len(self.items):
                self.duplicates += 1
                return []
            try:
                item = message_to_item(msg)
            except ValueError as exc:
                self._finish(MissionTransferError(f"download: vehicle sent a bad item: {exc}"))
                return [self._ack(mavlink.MAV_MISSION_ERROR)]
            self.items.append(item)
            return self._next(now_s)
        if kind == "MISSION_ACK":
            result = int(msg.type)
            if result == ACCEPTED:
                self.ignored += 1  # stale
            else:
                self._rejected(result)
            return []
        self.ignored += 1
        return []


class ClearClient(_Client):
    """Delete the vehicle's items of ``mission_type`` (MAV_MISSION_TYPE_ALL clears all)."""

    operation = "clear"

    def _clear(self) -> Message:
        return mavlink.MAVLink_mission_clear_all_message(
            self.target_system, self.target_component, self.mission_type
        )

    def start(self, now_s: float) -> list[Message]:
        self.state = "running"
        self._wait(now_s, self.timeouts.step_s, "MISSION_CLEAR_ALL", None, self._clear)
        return [self._clear()]

    def handle(self, msg: Message, now_s: float) -> list[Message]:
        if not self._relevant(msg) or msg.get_type() != "MISSION_ACK":
            self.ignored += 1
            return []
        result = int(msg.type)
        if result == ACCEPTED:
            self._finish()
        else:
            self._rejected(result)
        return []
