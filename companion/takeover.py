"""Takeover rules: when the companion may command the aircraft, and the hand-back at the end.

Inputs (observations, each with the vehicle time ``now_s``): the autopilot's mode from its
HEARTBEAT (:meth:`Takeover.observe_mode`), a setpoint refused with MAV_RESULT_FAILED
(:meth:`Takeover.observe_refusal`, ArduPlane's answer to a guided command outside GUIDED), and
the end of the mission (:meth:`Takeover.mission_complete`). Output: a :class:`Decision` from
:meth:`Takeover.step` — whether setpoints may be streamed now, and which mode (if any) to ask
for with DO_SET_MODE now. Rate: every loop tick. State: the :class:`Phase`, and (PX4) since
when the setpoint stream has run. Pure: no I/O.

The autopilot's modes come in as :class:`ModeRules`: :data:`ARDUPILOT_RULES` (the companion's
command mode is GUIDED; hand-back loiter -> LOITER, rtl -> RTL, auto -> AUTO) or
:data:`PX4_RULES` (command mode OFFBOARD; hand-back loiter -> HOLD, rtl -> RTL, auto ->
MISSION; modes compared as PX4's main/sub pair). Below, "the command mode" is GUIDED or
OFFBOARD.

Rules:
1. Command only while the vehicle is in the command mode (phase ACTIVE).
2. ``takeover=True`` asks for the command mode itself (every ``retry_s``, at most
   ``max_requests`` times) while the companion has never had control (phase WAITING). Without
   it the companion waits for a pilot/GCS to select the command mode.
3. When a pilot or GCS changes the mode away from the command mode while ACTIVE, stop at once
   (phase SUSPENDED) and never ask for it again; resume only when the command mode returns.
4. At the last waypoint: stop commanding and hand back per ``on_complete``, repeating the
   request every ``retry_s`` until the mode shows it (phase HANDING_BACK), then DONE. If
   someone else changes the mode meanwhile, DONE as well. After the companion handed back, a
   later command mode never resumes it.
5. An autopilot reboot (vehicle time went backwards) is no pilot's choice: a companion in
   control before it is WAITING again (rule 2 applies), see :meth:`Takeover.vehicle_rebooted`.

PX4 (``ModeRules.stream_before_switch_s`` set): PX4 accepts OFFBOARD only once offboard
setpoints have been arriving for a while (about 1 s, its "proof of life"), and leaves OFFBOARD
for its offboard-loss failsafe when they stop. So, unlike ArduPlane, setpoints are streamed
*before* the command mode:
- WAITING with a path and the mode known: stream (``Decision.command`` True; PX4 does not act
  on them outside OFFBOARD), so that a pilot can select OFFBOARD, and with ``takeover`` ask for
  OFFBOARD only once the stream has run ``stream_before_switch_s`` (vehicle time) without a
  break (no path: the stream and its clock stop).
- HANDING_BACK: keep streaming while the vehicle is still in OFFBOARD, so that the hand-back
  mode, not the offboard-loss failsafe, follows OFFBOARD.
- SUSPENDED and DONE: silent (rule 3: stop at once).
- A failsafe is no pilot's choice: leaving OFFBOARD while the HEARTBEAT reports a failsafe
  (PX4: system_status CRITICAL, e.g. its offboard-loss failsafe after a link outage longer
  than COM_OF_LOSS_T) makes an ACTIVE companion WAITING again, not SUSPENDED: it streams
  (PX4 goes back to OFFBOARD by itself once fresh setpoints clear the failsafe, as the user's
  intended mode is still OFFBOARD) and with ``takeover`` asks for OFFBOARD after the stream's
  second. If a pilot/GCS then selects another mode (no failsafe reported), it is SUSPENDED
  (rule 3).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

from companion.commands import Command, ModeRequest, Px4ModeRequest
from mission.conventions import (
    ARDUPLANE_MODE_NUMBERS,
    PX4_MODES,
    arduplane_mode_name,
    px4_custom_mode,
    px4_mode_from_custom,
    px4_mode_name,
)

__all__ = [
    "ARDUPILOT_RULES",
    "Decision",
    "ModeRules",
    "ON_COMPLETE_MODES",
    "PX4_RULES",
    "Phase",
    "Takeover",
    "TakeoverConfig",
    "mode_rules",
]

GUIDED = ARDUPLANE_MODE_NUMBERS["GUIDED"]
ON_COMPLETE_MODES: dict[str, int] = {
    "loiter": ARDUPLANE_MODE_NUMBERS["LOITER"],
    "rtl": ARDUPLANE_MODE_NUMBERS["RTL"],
    "auto": ARDUPLANE_MODE_NUMBERS["AUTO"],
}
_TIME_TOL_S = 5e-4  # vehicle time has 1 ms resolution


def _identity(custom_mode: int) -> int:
    return int(custom_mode)


def _px4_normal(custom_mode: int) -> int:
    return px4_custom_mode(px4_mode_from_custom(custom_mode))


def _arduplane_request(mode: int) -> Command:
    return ModeRequest(mode)


def _px4_request(mode: int) -> Command:
    main, sub = px4_mode_from_custom(mode)
    return Px4ModeRequest(main, sub)


@dataclass(frozen=True)
class ModeRules:
    """One autopilot's modes for the takeover rules: the command mode and the hand-back modes
    (HEARTBEAT.custom_mode values, as ``normalize`` leaves them), how to name a mode and ask
    for one (a command value), and — PX4 — how long the setpoint stream must have run before
    the command mode is asked for (None: setpoints only in the command mode, ArduPlane)."""

    autopilot: str
    command_mode: int
    on_complete: dict[str, int]
    normalize: Callable[[int], int] = _identity
    name: Callable[[int], str] = arduplane_mode_name
    request: Callable[[int], Command] = _arduplane_request
    stream_before_switch_s: float | None = None


ARDUPILOT_RULES = ModeRules("ardupilot", GUIDED, ON_COMPLETE_MODES)

#: PX4 wants the offboard stream for about a second before it accepts OFFBOARD (its commander
#: checks the offboard signal's age and rate); 1 s of vehicle time plus a margin of one 10 Hz
#: setpoint.
PX4_STREAM_BEFORE_SWITCH_S = 1.1

PX4_RULES = ModeRules(
    "px4",
    px4_custom_mode(PX4_MODES["OFFBOARD"]),
    {
        "loiter": px4_custom_mode(PX4_MODES["HOLD"]),
        "rtl": px4_custom_mode(PX4_MODES["RTL"]),
        "auto": px4_custom_mode(PX4_MODES["MISSION"]),
    },
    normalize=_px4_normal,
    name=px4_mode_name,
    request=_px4_request,
    stream_before_switch_s=PX4_STREAM_BEFORE_SWITCH_S,
)


def mode_rules(autopilot: str) -> ModeRules:
    """The rules for ``"ardupilot"`` or ``"px4"``; ValueError for any other name."""
    rules = {"ardupilot": ARDUPILOT_RULES, "px4": PX4_RULES}.get(autopilot)
    if rules is None:
        raise ValueError(f"no takeover rules for autopilot {autopilot!r} (ardupilot or px4)")
    return rules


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
    """The takeover state machine (see the module docstring) for the autopilot ``rules``."""

    def __init__(
        self, config: TakeoverConfig | None = None, rules: ModeRules | None = None
    ) -> None:
        self.config = config or TakeoverConfig()
        self.rules = rules or ARDUPILOT_RULES
        self.phase = Phase.WAITING
        self.mode: int | None = None
        self.transitions: list[tuple[float, Phase, str]] = []
        self._last_request_s = -math.inf
        self._requests = 0
        self.stream_since_s: float | None = None  # PX4: the running stream's start
        self._after_failsafe = False  # PX4: WAITING because a failsafe left OFFBOARD

    def _to(self, phase: Phase, now_s: float, why: str) -> None:
        if phase is not self.phase:
            self.phase = phase
            self.transitions.append((now_s, phase, why))
            self._last_request_s = -math.inf
            self._requests = 0

    @property
    def target_mode(self) -> int:
        return self.rules.on_complete[self.config.on_complete]

    def observe_mode(self, custom_mode: int, now_s: float, failsafe: bool = False) -> None:
        """The autopilot's current mode (HEARTBEAT.custom_mode) from a HEARTBEAT; ``failsafe``:
        the HEARTBEAT reports a failsafe (used by the PX4 rules only)."""
        self.mode = self.rules.normalize(custom_mode)
        guided = self.mode == self.rules.command_mode
        px4 = self.rules.stream_before_switch_s is not None
        failsafe = failsafe and px4
        if self.phase in (Phase.WAITING, Phase.SUSPENDED) and guided:
            self._after_failsafe = False
            self._to(Phase.ACTIVE, now_s, "GUIDED" if not px4 else self.rules.name(self.mode))
        elif self.phase is Phase.ACTIVE and not guided and failsafe:
            self._to(Phase.WAITING, now_s, f"failsafe: {self._mode_text()}")
            self._after_failsafe = True
        elif self.phase is Phase.WAITING and self._after_failsafe and not guided and not failsafe:
            self._after_failsafe = False
            self._to(Phase.SUSPENDED, now_s, f"mode changed to {self._mode_text()}")
        elif self.phase is Phase.ACTIVE and not guided:
            self._to(Phase.SUSPENDED, now_s, f"mode changed to {self._mode_text()}")
        elif self.phase is Phase.HANDING_BACK and not guided:
            why = "handed back" if self.mode == self.target_mode else f"mode {self._mode_text()}"
            self._to(Phase.DONE, now_s, why)

    def _mode_text(self) -> str:
        """The mode as the transitions name it: ArduPlane's number (as ever), PX4's name."""
        if self.rules.stream_before_switch_s is None:
            return str(self.mode)
        return self.rules.name(self.mode)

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
        self._after_failsafe = False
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
        takeover request (and, PX4, the stream before it)."""
        if self.rules.stream_before_switch_s is not None:
            return self._step_streaming_first(now_s, ready)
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

    def _request(self, wants: int | None, now_s: float) -> int | None:
        cfg = self.config
        if (
            wants is not None
            and self._requests < cfg.max_requests
            and now_s - self._last_request_s >= cfg.retry_s
        ):
            self._last_request_s = now_s
            self._requests += 1
            return wants
        return None

    def _step_streaming_first(self, now_s: float, ready: bool) -> Decision:
        """:meth:`step` for an autopilot that wants the stream before the command mode (PX4,
        the module docstring's PX4 rules)."""
        phase = self.phase
        wants = None
        stream = False
        if phase is Phase.WAITING:
            stream = ready and self.mode is not None
            if not stream:
                self.stream_since_s = None
            else:
                if self.stream_since_s is None:
                    self.stream_since_s = now_s
                ran = now_s - self.stream_since_s
                if self.config.takeover and ran >= self.rules.stream_before_switch_s - _TIME_TOL_S:
                    wants = self.rules.command_mode
        elif phase is Phase.ACTIVE:
            stream = True
        elif phase is Phase.HANDING_BACK:
            stream = self.mode == self.rules.command_mode
            wants = self.target_mode
        if phase is not Phase.WAITING:
            self.stream_since_s = None
        return Decision(stream, self._request(wants, now_s), phase)
