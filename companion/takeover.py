"""Takeover rules: when the companion may command the aircraft, and the hand-back at the end.

Inputs (observations, each with the vehicle time ``now_s``): the autopilot's mode from its
HEARTBEAT (:meth:`Takeover.observe_mode`), a setpoint refused with MAV_RESULT_FAILED
(:meth:`Takeover.observe_refusal`, ArduPlane's answer to a guided command outside GUIDED), and
the end of the mission (:meth:`Takeover.mission_complete`). Output: a :class:`Decision` from
:meth:`Takeover.step` — whether setpoints may be streamed now, and which mode (if any) to ask
for with DO_SET_MODE now. Rate: every loop tick. State: the :class:`Phase`. Pure: no I/O.

Rules:
1. Command only while the vehicle is in GUIDED (phase ACTIVE).
2. ``takeover=True`` asks for GUIDED itself (every ``retry_s``, at most ``max_requests`` times)
   while the companion has never had control (phase WAITING). Without it the companion waits
   for a pilot/GCS to select GUIDED.
3. When a pilot or GCS changes the mode away from GUIDED while ACTIVE, stop at once (phase
   SUSPENDED) and never ask for GUIDED again; resume only when GUIDED returns.
4. At the last waypoint: stop commanding and hand back per ``on_complete`` (loiter -> LOITER,
   rtl -> RTL, auto -> AUTO), repeating the request every ``retry_s`` until the mode shows it
   (phase HANDING_BACK), then DONE. If someone else changes the mode meanwhile, DONE as well.
   After the companion handed back, a later GUIDED never resumes it.
5. An autopilot reboot (vehicle time went backwards) is no pilot's choice: a companion in
   control before it is WAITING again (rule 2 applies), see :meth:`Takeover.vehicle_rebooted`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from mission.conventions import ARDUPLANE_MODE_NUMBERS

__all__ = ["Decision", "Phase", "Takeover", "TakeoverConfig", "ON_COMPLETE_MODES"]

GUIDED = ARDUPLANE_MODE_NUMBERS["GUIDED"]
ON_COMPLETE_MODES: dict[str, int] = {
    "loiter": ARDUPLANE_MODE_NUMBERS["LOITER"],
    "rtl": ARDUPLANE_MODE_NUMBERS["RTL"],
    "auto": ARDUPLANE_MODE_NUMBERS["AUTO"],
}


class Phase(enum.Enum):
    WAITING = "waiting"  # never had control yet
    ACTIVE = "active"  # in GUIDED, commanding
    SUSPENDED = "suspended"  # a pilot/GCS left GUIDED; waiting for GUIDED to return
    HANDING_BACK = "handing_back"  # mission done, asking for the on-complete mode
    DONE = "done"  # handed back; never commands again


@dataclass(frozen=True)
class TakeoverConfig:
    takeover: bool = False
    on_complete: str = "loiter"
    retry_s: float = 1.0
    max_requests: int = 10

    def __post_init__(self) -> None:
        if self.on_complete not in ON_COMPLETE_MODES:
            raise ValueError(
                f"on_complete must be one of {sorted(ON_COMPLETE_MODES)}, got {self.on_complete!r}"
            )
        if not self.retry_s > 0.0:
            raise ValueError(f"retry_s must be > 0, got {self.retry_s}")


@dataclass(frozen=True)
class Decision:
    """What to do now: stream setpoints (``command``) and/or send DO_SET_MODE(``request_mode``)."""

    command: bool
    request_mode: int | None
    phase: Phase


class Takeover:
    """The takeover state machine (see the module docstring)."""

    def __init__(self, config: TakeoverConfig | None = None) -> None:
        self.config = config or TakeoverConfig()
        self.phase = Phase.WAITING
        self.mode: int | None = None
        self.transitions: list[tuple[float, Phase, str]] = []
        self._last_request_s = -math.inf
        self._requests = 0

    def _to(self, phase: Phase, now_s: float, why: str) -> None:
        if phase is not self.phase:
            self.phase = phase
            self.transitions.append((now_s, phase, why))
            self._last_request_s = -math.inf
            self._requests = 0

    @property
    def target_mode(self) -> int:
        return ON_COMPLETE_MODES[self.config.on_complete]

    def observe_mode(self, custom_mode: int, now_s: float) -> None:
        """The autopilot's current mode (ArduPlane custom_mode) from a HEARTBEAT."""
        self.mode = int(custom_mode)
        guided = self.mode == GUIDED
        if self.phase in (Phase.WAITING, Phase.SUSPENDED) and guided:
            self._to(Phase.ACTIVE, now_s, "GUIDED")
        elif self.phase is Phase.ACTIVE and not guided:
            self._to(Phase.SUSPENDED, now_s, f"mode changed to {self.mode}")
        elif self.phase is Phase.HANDING_BACK and not guided:
            why = "handed back" if self.mode == self.target_mode else f"mode {self.mode}"
            self._to(Phase.DONE, now_s, why)

    def vehicle_rebooted(self, now_s: float, before_s: float) -> None:
        """The autopilot rebooted (vehicle time went back from ``before_s`` to ``now_s``): it
        came back in its boot mode, which no pilot chose. A companion that was in control
        (ACTIVE, or SUSPENDED by the boot mode's HEARTBEAT, seen at ``before_s``) is WAITING
        again, so ``takeover`` asks for GUIDED once more; one a pilot had suspended before the
        reboot stays SUSPENDED."""
        rebooted_away = (
            self.phase is Phase.SUSPENDED
            and bool(self.transitions)
            and self.transitions[-1][0] >= before_s - 1e-6
        )
        if self.phase is Phase.ACTIVE or rebooted_away:
            # the mode known now may be from before the reboot: the next HEARTBEAT decides
            self.mode = None
            self._to(Phase.WAITING, now_s, "autopilot rebooted")

    def observe_refusal(self, now_s: float) -> None:
        """A guided setpoint was refused (MAV_RESULT_FAILED): the vehicle left GUIDED."""
        if self.phase is Phase.ACTIVE:
            self._to(Phase.SUSPENDED, now_s, "setpoint refused")

    def mission_complete(self, now_s: float) -> None:
        """The last waypoint was reached: stop commanding and hand back."""
        if self.phase is Phase.ACTIVE:
            self._to(Phase.HANDING_BACK, now_s, "mission complete")
        elif self.phase in (Phase.WAITING, Phase.SUSPENDED):
            # a pilot/GCS has the aircraft: leave its mode alone
            self._to(Phase.DONE, now_s, "mission complete while not in control")

    def step(self, now_s: float, ready: bool = True) -> Decision:
        """The decision at vehicle time ``now_s``; ``ready`` False (no path yet) defers the
        takeover request."""
        request = None
        cfg = self.config
        wants = None
        if self.phase is Phase.WAITING and cfg.takeover and self.mode is not None and ready:
            wants = GUIDED
        elif self.phase is Phase.HANDING_BACK:
            wants = self.target_mode
        if (
            wants is not None
            and self._requests < cfg.max_requests
            and now_s - self._last_request_s >= cfg.retry_s
        ):
            request = wants
            self._last_request_s = now_s
            self._requests += 1
        return Decision(self.phase is Phase.ACTIVE, request, self.phase)
