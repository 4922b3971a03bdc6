"""The companion's rate loops, on vehicle time: state -> tracks -> replans -> setpoints -> status.

Inputs: a :class:`companion.fly.startup.FlySetup` (the link, the decoder, the flight plan, the
config, what the vehicle said during start-up) and a
:class:`companion.fly.replanner.PlanSource`; then the typed values the link decodes
(:class:`companion.decode.VehicleState`, ``VehicleMode``, ``TrafficReport``, ``CommandAck``,
``VehicleTimeReset``, ...). Outputs: command values (:mod:`companion.commands`: setpoints and
mode requests) sent through :func:`companion.encode.command` and the link, planner log lines,
the status line. State: the current path, the takeover phase, the schedules, the tracker,
counters. No pymavlink here: the runner sees values only.

The path of one GLOBAL_POSITION_INT to the DO_REPOSITION it causes (9 hops):

1. ``Port.read`` -> bytes (:mod:`companion.link`);
2. ``Link.poll``: parse, accept (identity, sysid), tlog, link health;
3. ``Decoder.decode`` -> ``VehicleState`` (:mod:`companion.decode`, ``StateAssembler``);
4. ``Runner.handle`` -> ``Runner.tick`` (this module);
5. ``Takeover.step`` -> may we command? (:mod:`companion.takeover`);
6. ``SetpointStream.make`` -> ``Reposition`` value (:mod:`companion.setpoints`, with
   ``field_course`` over the current ``PathTable``);
7. ``encode.command`` -> COMMAND_INT DO_REPOSITION (:mod:`companion.encode`);
8. ``Link.send``: pack, tlog;
9. ``Port.write``.

Time: every loop runs on *vehicle time* (time_boot_ms of GLOBAL_POSITION_INT), ticked once per
GLOBAL_POSITION_INT (>= 10 Hz):
- replans every ``replan_period_s`` (t_s, default 0.1 s). A replan submitted at vehicle time t
  (for the aircraft's position at t + t_s) is applied at the first tick at or after t + t_s —
  not earlier, even if the worker finished sooner in wall time — so the same flight gives the
  same decisions at any SITL speedup as long as the planner keeps up. If it is not back by
  then it is applied when it arrives (``late``); meanwhile the last good path is flown. An
  infeasible or failing replan keeps the last good path (logged). The next replan is submitted
  once the previous one has been applied.
- setpoints at their rate (default 5 Hz) while the takeover rules allow commanding;
- the status line every ``status_period_s`` (1 s).
A vehicle-time jump backwards (autopilot reboot) resets the schedules, the tracks (their times
are on the old clock) and — unless the aircraft was within ``KEEP_PATH_WITHIN_M`` of its path,
when path and planner are kept — the planner (a new plan from wherever the aircraft is to the
waypoints not yet reached; no setpoints until it is there), requests the streams and home
again (the rebooted autopilot's rates are its defaults), and re-reads home and the mission
(``resync``, :func:`companion.fly.app.fly` gives it: a changed mission replaces the plan). A
companion that was in control is WAITING again (``Takeover.vehicle_rebooted``): with
``--takeover`` it asks for GUIDED (OFFBOARD on PX4) again, since the boot mode is no pilot's choice.

Lockstep (``FlyConfig.lockstep``, ``swerve fly --lockstep``; the SITL side and the message are
described in :mod:`fdm.sim`): the vehicle waits at every GLOBAL_POSITION_INT until the
companion acknowledges it, so the companion's decisions must not depend on wall time either.
At each new vehicle time the runner
- applies the replan due then, waiting for the worker if it is not back yet (at most
  ``lockstep_wait_s`` wall, after which it is ``late`` as above), so a result is never late
  just because the machine is busy — with the optimiser's wall-clock deadline off
  (``swerve fly --lockstep`` sets it so; the evaluation budget bounds each replan), the same
  flight gives the same paths;
- then sends its setpoints and mode requests, and last the acknowledgement
  (:class:`companion.commands.LockstepAck`, the tick's time_boot_ms) on the same link, so the
  SITL has everything for tick k before it steps past k;
- a repeat of a vehicle time already ticked (the SITL's keep-alive) is acknowledged again,
  not ticked again; with nothing new for ``lockstep_resend_s`` wall the last acknowledgement
  is sent again (a lost datagram must not stall the flight);
- once the hand-back is done nothing more is ticked or acknowledged, so the vehicle stops at
  the same vehicle time in every run.

Planner log (one JSON line per applied replan): ``t_s`` (vehicle time it was asked for),
``applied_t_s``, ``latency_ms`` (wall), ``late``, ``feasible``, ``cost``, ``intruders``
(considered), ``leg``, ``complete``, the planner's own fields (``accepted``, ``flags``, ...) and,
when the path changed, ``path_ne`` (the new path, north/east m, ~25 m apart); failing replans
carry ``error``; ``event`` lines (``replan_overdue``, ``input_dropped``, ``exit``) carry no
latency. ``input_dropped`` is written at the status period when input was dropped since the
previous one (or since the runner started): the totals so far of
:meth:`Runner.input_counters` (non-zero entries) and the number of tracks held.
"""

from __future__ import annotations

import math
import sys
import threading
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING

import numpy as np

from companion import encode
from companion.commands import Command, LockstepAck
from companion.decode import CommandAck, TrafficReport, VehicleMode, VehicleTimeReset
from companion.fly.replanner import PlanOutcome, PlanSource
from companion.fly.worker import PlannerWorker
from companion.guidance.vector_field import GuidanceParams
from companion.link import DROP_COUNTERS
from companion.logs import PlannerLog, status_line
from companion.setpoints import SetpointConfig, SetpointStream
from companion.state import VehicleState
from companion.takeover import Phase, Takeover, TakeoverConfig, mode_rules
from companion.tracker import Tracker, TrackerConfig

if TYPE_CHECKING:
    from companion.fly.startup import FlySetup

__all__ = ["FlyConfig", "Runner", "KEEP_PATH_WITHIN_M"]

#: After a vehicle-time reset the path is kept when the aircraft was this close to it (m).
KEEP_PATH_WITHIN_M = 150.0


@dataclass(frozen=True)
class FlyConfig:
    setpoints: SetpointConfig = field(default_factory=SetpointConfig)
    takeover: TakeoverConfig = field(default_factory=TakeoverConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    guidance: GuidanceParams = field(default_factory=GuidanceParams)
    replan_period_s: float = 0.1
    status_period_s: float = 1.0
    overdue_s: float = 1.0  # wall seconds after which a running replan is logged as overdue
    path_log_m: float = 25.0  # spacing of the path points logged when the path changes
    lockstep: bool = False  # acknowledge every vehicle time; wait for replans (module doc)
    lockstep_wait_s: float = 50.0  # wall seconds a lockstep tick waits for its replan at most
    lockstep_resend_s: float = 0.5  # wall seconds of silence before the last ack is resent
    autopilot: str = "ardupilot"  # "ardupilot" | "px4": the takeover rules and mission form

    def __post_init__(self) -> None:
        if not self.replan_period_s > 0:
            raise ValueError(f"replan_period_s must be > 0, got {self.replan_period_s}")
        mode_rules(self.autopilot)  # ValueError for an unknown autopilot


def _or_zero(time_s: float | None) -> float:
    return time_s if time_s is not None else 0.0


def _decimated(points_m: np.ndarray, spacing_m: float) -> list[list[float]]:
    """Path points (M, 2) thinned to about ``spacing_m`` apart (ends kept), rounded to 0.1 m."""
    keep = [0]
    for i in range(1, len(points_m)):
        if np.hypot(*(points_m[i] - points_m[keep[-1]])) >= spacing_m:
            keep.append(i)
    if keep[-1] != len(points_m) - 1:
        keep.append(len(points_m) - 1)
    return np.round(points_m[keep], 1).tolist()


class Runner:
    """The companion's loops (see the module docstring), built once from a start-up.

    The start-up's ``backlog`` (what the vehicle said while the runner did not exist yet) is
    taken in first, as the values arrived, without running the loops: the mode history, the
    traffic, the acks and the latest state are as if the runner had seen them live.
    """

    def __init__(
        self,
        setup: FlySetup,
        planner: PlanSource,
        *,
        planner_log: PlannerLog | None = None,
        status_out: IO[str] | None = sys.stderr,
        worker: PlannerWorker | None = None,
        resync: Callable[[Runner], list] | None = None,
    ) -> None:
        config = setup.config
        self.link = setup.link
        self.decoder = setup.decoder
        self.config = config
        self.plan = setup.plan
        self.planner = planner
        self.tracker = Tracker(config.tracker)
        self.takeover = Takeover(config.takeover, mode_rules(config.autopilot))
        self.planner_log = planner_log
        self.status_out = status_out
        self.worker = worker if worker is not None else PlannerWorker()
        self.setpoints = SetpointStream(config.setpoints, config.guidance)
        self.counters: Counter[str] = Counter()
        self.mode_name = "?"
        self.state: VehicleState | None = None
        self.table = None
        self.outcome: PlanOutcome | None = None
        self.last_replan_ms: float | None = None
        # vehicle times of the latest setpoints (bounded: the companion may fly for hours)
        self.setpoint_times_s: deque[float] = deque(maxlen=1024)
        self._ticked_s: float | None = None  # lockstep: the latest vehicle time ticked
        self._acked_ms: int | None = None
        self._last_ack_wall = -math.inf
        self._pending = None  # a finished job waiting for its vehicle time
        self._job_time_s: float | None = None
        self._overdue_logged = False
        self._next_plan_s = -math.inf
        self._next_status_s = -math.inf
        self.resync = resync
        self.resync_due = False
        for value in setup.backlog:
            self._take(value, live=False)
        self._drops_logged = self._drops_total()  # what start-up dropped is not news
        if setup.fence_error is not None:
            self.counters["fence_download_failed"] += 1

    def close(self) -> None:
        if self.worker is not None:
            self.worker.close()

    @property
    def done(self) -> bool:
        return self.takeover.phase is Phase.DONE

    @property
    def now_s(self) -> float | None:
        return self.decoder.time_s

    def input_counters(self) -> dict[str, dict[str, int]]:
        """What was dropped of the vehicle's input, by stage: ``link_dropped`` (the link's
        :data:`companion.link.DROP_COUNTERS`), ``decode_rejected`` (``TYPE.reason``) and
        ``traffic_rejected`` (the tracker's reasons, plus ``before_origin``: ADS-B before the
        local origin was known)."""
        traffic = self.tracker.rejected
        traffic["before_origin"] = self.counters["adsb_before_origin"]
        return {
            "link_dropped": {k: self.link.counters[k] for k in DROP_COUNTERS},
            "decode_rejected": dict(self.decoder.rejected),
            "traffic_rejected": traffic,
        }

    # -- values from the vehicle ------------------------------------------------------------
    def handle(self, value) -> None:
        """Take one decoded value; a new state runs the loops (in lockstep: a new vehicle
        time, then acknowledged)."""
        if not self._take(value, live=True):
            return
        if not self.config.lockstep:
            self.tick(value.time_s)
            return
        if self.done:
            return  # handed back: the vehicle stops here, the same in every run
        if self._ticked_s is None or value.time_s > self._ticked_s:
            self._ticked_s = value.time_s
            self.tick(value.time_s)
        self._ack(value.time_s)

    def _ack(self, time_s: float) -> None:
        self._acked_ms = int(round(time_s * 1000.0))
        self._send(LockstepAck(self._acked_ms))
        self._last_ack_wall = self.link.clock()
        self.counters["lockstep_acks"] += 1

    def _take(self, value, live: bool) -> bool:
        """Observe ``value``; True when it is a new state (the loops are due)."""
        if isinstance(value, VehicleMode):
            self.mode_name = value.name
            self.takeover.observe_mode(value.custom_mode, _or_zero(value.time_s), value.in_failsafe)
        elif isinstance(value, TrafficReport):
            if value.origin is None or value.time_s is None:
                self.counters["adsb_before_origin"] += 1
            else:
                st = self.state
                own = None if st is None else (st.north_m, st.east_m, st.down_m)
                self.tracker.update(value, value.origin, own[2] if own else None, own)
        elif isinstance(value, CommandAck):
            self.counters[f"ack.{value.command}.{value.result}"] += 1
            if value.answers_setpoint and value.refused:
                self.takeover.observe_refusal(_or_zero(value.time_s))
        elif isinstance(value, VehicleTimeReset):
            self._vehicle_reset(value, live)
        elif isinstance(value, VehicleState):
            self.state = value
            return True
        return False

    def _vehicle_reset(self, value: VehicleTimeReset, live: bool) -> None:
        self.counters["vehicle_time_reset"] += 1
        self._next_plan_s = self._next_status_s = -math.inf
        self._pending = None
        self._job_time_s = None
        self._ticked_s = None
        self.setpoints.reset()
        # the tracks carry the old clock's times (later than any new report): start afresh
        counters = self.tracker.counters
        self.tracker = Tracker(self.config.tracker)
        self.tracker.counters = counters
        # a reboot does not move the aircraft: near its path (the last state is one boot
        # silence old) the planner and path are kept (the planner holds no clock, only
        # geometry and progress) and it resumes at once; anywhere else, plan afresh from where
        # it is (no path until then). During start-up there was no planner running yet.
        reset = getattr(self.planner, "reset", None)
        if live and callable(reset) and not self._near_path(KEEP_PATH_WITHIN_M):
            reset()
            self.table = None
            self.outcome = None
        elif live:
            self.counters["plan_kept_over_reset"] += 1
        if live:
            # a rebooted autopilot: back in its boot mode, its stream rates at their defaults
            self.takeover.vehicle_rebooted(value.time_s, value.previous_s)
            self.link.home_received = False
            self.link.request_streams()
            self.resync_due = True

    def _near_path(self, within_m: float) -> bool:
        """The last known position is within ``within_m`` of the current path."""
        if self.table is None or self.state is None:
            return False
        rel = self.table.points_m - np.array([self.state.north_m, self.state.east_m])
        return bool(np.min(np.hypot(rel[:, 0], rel[:, 1])) <= within_m)

    # -- loops --------------------------------------------------------------------------------
    def tick(self, now_s: float) -> None:
        """One pass of the rate loops at vehicle time ``now_s``."""
        self._collect(now_s)
        self._maybe_replan(now_s)
        self._command(now_s)
        if now_s >= self._next_status_s:
            self._next_status_s = now_s + self.config.status_period_s
            self._status(now_s)
            self._log_drops(now_s)

    def _drops_total(self) -> int:
        return sum(sum(stage.values()) for stage in self.input_counters().values())

    def _log_drops(self, now_s: float) -> None:
        total = self._drops_total()
        if total == self._drops_logged:
            return
        self._drops_logged = total
        counts = self.input_counters()
        record = {"t_s": now_s, "event": "input_dropped", "tracks": len(self.tracker)}
        record.update({k: {r: n for r, n in v.items() if n} for k, v in counts.items()})
        self._log(record)

    def _collect(self, now_s: float) -> None:
        worker = self.worker
        if self._pending is None and self._job_time_s is None:
            if worker.poll() is not None:  # a job from before a vehicle-time reset
                self.counters["replans_stale"] += 1
        if self._pending is None and self._job_time_s is not None:
            self._pending = worker.poll()
            due = self._job_time_s + self.config.replan_period_s
            if self._pending is None and self.config.lockstep and now_s >= due - 5e-4:
                # the vehicle waits for us: the replan is applied at its vehicle time
                self._pending = worker.wait(self.config.lockstep_wait_s)
            if self._pending is None and worker.busy_for_s() > self.config.overdue_s:
                if not self._overdue_logged:
                    self._overdue_logged = True
                    self.counters["replan_overdue"] += 1
                    self._log(
                        {"t_s": now_s, "event": "replan_overdue", "job_t_s": self._job_time_s}
                    )
        if self._pending is None:
            return
        due = self._pending.tag + self.config.replan_period_s
        if now_s < due - 5e-4:
            return  # finished early in wall time: apply at its vehicle time
        result, self._pending, self._job_time_s = self._pending, None, None
        self._overdue_logged = False
        self._apply(result, now_s, late=now_s > due + 5e-4)  # not applied at its vehicle time

    def _apply(self, result, now_s: float, late: bool) -> None:
        self.last_replan_ms = result.latency_s * 1e3
        record = {
            "t_s": result.tag,
            "applied_t_s": now_s,
            "latency_ms": round(result.latency_s * 1e3, 3),
            "late": late,
        }
        self.counters["replans"] += 1
        if late:
            self.counters["replans_late"] += 1
        if result.error is not None:
            self.counters["replan_errors"] += 1
            record.update(feasible=False, error=f"{type(result.error).__name__}: {result.error}")
            record["kept_previous"] = True
            self._log(record)
            return
        outcome: PlanOutcome = result.value
        record.update(
            feasible=bool(outcome.feasible),
            cost=outcome.cost,
            intruders=outcome.intruders,
            leg=outcome.leg,
            complete=outcome.complete,
        )
        record.update(outcome.info)
        # the PlanSource owns the infeasible fallback (its table is then the last good path)
        if outcome.table is not None:
            if outcome.table is not self.table:
                record["path_ne"] = _decimated(outcome.table.points_m, self.config.path_log_m)
            self.table = outcome.table
        if not outcome.feasible:
            self.counters["replans_infeasible"] += 1
        self.outcome = outcome
        self._log(record)
        if outcome.complete:
            self.takeover.mission_complete(now_s)

    def _maybe_replan(self, now_s: float) -> None:
        if now_s < self._next_plan_s - 5e-4:
            return
        if self._job_time_s is not None:
            self.counters["replan_busy"] += 1
            return
        state = self.state
        tracks = self.tracker.tracks(now_s, [state.north_m, state.east_m, state.down_m])
        if self.worker.submit(now_s, self.planner.replan, state, tracks, now_s):
            self._job_time_s = now_s
            base = self._next_plan_s if math.isfinite(self._next_plan_s) else now_s
            self._next_plan_s = max(base + self.config.replan_period_s, now_s)
        else:
            self.counters["replan_busy"] += 1

    def _altitude_m(self) -> float:
        wps = self.plan.waypoints
        leg = self.outcome.leg if self.outcome is not None and self.outcome.leg is not None else 0
        return wps[min(max(leg, 0), len(wps) - 1)].alt_m

    def _send(self, command: Command) -> None:
        link = self.link
        link.send(encode.command(command, link.target_system, link.target_component))

    def _command(self, now_s: float) -> None:
        decision = self.takeover.step(now_s, ready=self.table is not None)
        if decision.request_mode is not None:
            rules = self.takeover.rules
            self._send(rules.request(decision.request_mode))
            self.counters[f"set_mode.{rules.name(decision.request_mode)}"] += 1
        if not decision.command or self.table is None:
            self.setpoints.reset()
            return
        home = self.decoder.home
        setpoint = self.setpoints.make(
            self.table,
            self.state,
            self._altitude_m(),
            home.alt_amsl_m if home is not None else None,
            now_s,
        )
        if setpoint is not None:
            self._send(setpoint)
            self.setpoint_times_s.append(now_s)
            self.counters["setpoints"] += 1

    def _log(self, record: dict) -> None:
        if self.planner_log is not None:
            self.planner_log.write(record)

    def _status(self, now_s: float) -> None:
        if self.status_out is None:
            return
        nearest = None
        if self.state is not None:
            own = np.array([self.state.north_m, self.state.east_m, self.state.down_m])
            nearest = self.tracker.nearest(now_s, own)
        leg = self.outcome.leg if self.outcome is not None else None
        leg = leg + 1 if leg is not None else None  # 1-based for people
        legs = self.outcome.legs if self.outcome is not None else None
        line = status_line(
            time_s=now_s,
            mode=self.mode_name,
            phase=self.takeover.phase.value,
            leg=leg,
            legs=legs,
            nearest_m=nearest[1] if nearest else None,
            nearest_icao=nearest[0].icao if nearest else None,
            replan_ms=self.last_replan_ms,
            setpoints=self.counters["setpoints"],
        )
        print(line, file=self.status_out, flush=True)

    # -- the loop -----------------------------------------------------------------------------
    def run(self, stop: threading.Event, poll_s: float = 0.02) -> None:
        """Poll the link and run the loops until ``stop`` is set or the hand-back is done."""
        while not stop.is_set() and not self.done:
            self.step(poll_s)
            if self.link.tlog is not None:
                self.link.tlog.flush()
            if (
                self.config.lockstep
                and self._acked_ms is not None
                and self.link.clock() - self._last_ack_wall >= self.config.lockstep_resend_s
            ):
                self._send(LockstepAck(self._acked_ms))  # keep-alive: a lost ack must not stall
                self._last_ack_wall = self.link.clock()
                self.counters["lockstep_ack_resends"] += 1

    def _resync(self) -> None:
        """After an autopilot reboot: re-read home and the mission (``resync``, which pumps
        the link itself and returns what the vehicle said meanwhile); that backlog is taken
        in without running the loops (the rebooted vehicle is not in GUIDED yet)."""
        self.resync_due = False
        if self.resync is None:
            return
        self.counters["resyncs"] += 1
        try:
            backlog = self.resync(self)
        except Exception as exc:  # noqa: BLE001 - keep flying the plan we have
            self.counters["resync_failed"] += 1
            self._log({"t_s": self.now_s, "event": "resync_failed", "error": str(exc)})
            return
        for value in backlog:
            self._take(value, live=True)

    def step(self, timeout_s: float = 0.0) -> None:
        """Take what the link has (waiting at most ``timeout_s``), value by value."""
        for value in self.link.receive(self.decoder, timeout_s):
            self.handle(value)
        if self.resync_due:
            self._resync()
