"""Orchestrate one demo flight: ``swerve sitl`` and ``swerve fly`` as separate processes.

Inputs: a validated scenario (built-in name or file), an output directory, a speedup.
Outputs (in the output directory): ``truth.jsonl`` (the SITL's truth log), ``fly.tlog`` (the
companion's MAVLink log), ``planner.jsonl`` (one line per replan), ``sitl.log`` / ``fly.log``
(the processes' stderr), then ``summary.json`` and ``report.png`` written by the caller.

The two processes meet only over MAVLink on 127.0.0.1: the SITL sends to a free UDP port
(``udpout``) where the companion listens (``udpin``), as ArduPilot SITL with
``--out`` would. Both are started in their own sessions and ended by PID: SIGINT first
(both flush their logs on it), SIGKILL only if one does not exit in time.

The companion starts first (``--preplan``: it plans its initial path from the scenario's
start before connecting), the SITL once the companion says its path is ready. The flight
ends when the companion exits (it hands back at the last waypoint), when the
SITL reaches the scenario's duration and exits, or at the wall-clock limit.

With ``lockstep`` both get ``--lockstep`` (:mod:`fdm.sim`): vehicle time advances only as the
companion acknowledges it, the speedup is a cap, and the flight — its truth log byte for
byte — is the same at any machine load. The SITL then holds at the tick after the hand-back
until it is stopped, so the truth log ends at the same vehicle time in every run. The wall
limit allows for running slower than the speedup.

Faults: the SITL applies the scenario's vehicle faults itself (:mod:`fdm.faults`); the
companion's — ``faults.companion_kill`` — are applied here, on vehicle time read from the
truth log the SITL writes: at the first truth sample at or after ``at_s`` the companion is
sent SIGKILL (no chance to flush or hand back, as a crash); with ``restart_after_s`` a new
companion is started once the truth log reaches the kill time plus that delay, with
``--takeover`` (ArduPlane: the vehicle is still in GUIDED, loitering at the last setpoint, so
it takes over at once; PX4: the offboard-loss failsafe has left OFFBOARD, so it streams for a
second and asks for OFFBOARD again) and without ``--preplan`` (it plans from where the
aircraft is; its first plan includes the offline paths through the zones, ~10 s of wall time
on a busy 2-core machine, during which the aircraft keeps loitering). The restarted
companion logs under ``restart/`` (``restart/fly.tlog``, ``restart/planner.jsonl``,
``fly-restart.log``). Each kill and restart is a line of ``faults.jsonl``
(``{"t_s", "what": "fault", "fault": "companion_kill", "phase": "start" | "end", "pid"}``;
``t_s`` is the latest truth sample's time when the signal was sent or the process started).
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "INPUT_COUNTER_KEYS",
    "DemoPaths",
    "FlightOutcome",
    "free_udp_port",
    "fly_scenario",
    "input_counters",
]

#: summary.json keys the demo adds from the companion's exit record (planner log, ``event:
#: exit``): dicts reason -> count of the vehicle input the companion dropped —
#: ``traffic_rejected`` (ADS-B reports, by tracker rule: :mod:`companion.tracker`, plus
#: ``before_origin``), ``link_dropped`` (received frames dropped by the link: bad CRC or garbage,
#: unknown ids, other systems, before the autopilot's heartbeat) and ``decode_rejected``
#: (messages of unusable content, ``TYPE.reason``). None when the companion wrote no exit
#: record (it was killed).
INPUT_COUNTER_KEYS = ("traffic_rejected", "link_dropped", "decode_rejected")
READY_EXTRA_S = 120.0  # beyond the wall limit, for the companion to get ready (a first run
# compiles the planner's kernels: companion.warmup)


@dataclass(frozen=True)
class DemoPaths:
    """Where one demo run writes its files."""

    out_dir: Path

    @property
    def truth(self) -> Path:
        return self.out_dir / "truth.jsonl"

    @property
    def tlog(self) -> Path:
        return self.out_dir / "fly.tlog"

    @property
    def planner_log(self) -> Path:
        return self.out_dir / "planner.jsonl"

    @property
    def summary(self) -> Path:
        return self.out_dir / "summary.json"

    @property
    def report(self) -> Path:
        return self.out_dir / "report.png"

    @property
    def sitl_log(self) -> Path:
        return self.out_dir / "sitl.log"

    @property
    def fly_log(self) -> Path:
        return self.out_dir / "fly.log"

    @property
    def faults_log(self) -> Path:
        return self.out_dir / "faults.jsonl"

    @property
    def restart_dir(self) -> Path:
        return self.out_dir / "restart"

    @property
    def restart_fly_log(self) -> Path:
        return self.out_dir / "fly-restart.log"


@dataclass(frozen=True)
class FlightOutcome:
    """How the two processes ended."""

    ended_by: str  # "companion-exit", "sitl-exit", "wall-timeout", "interrupted"
    fly_returncode: int | None
    sitl_returncode: int | None
    wall_seconds: float


def free_udp_port() -> int:
    """An unused UDP port on 127.0.0.1 (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def input_counters(planner_records) -> dict[str, dict[str, int] | None]:
    """The :data:`INPUT_COUNTER_KEYS` of summary.json from the planner log's last exit record."""
    exits = [r for r in planner_records if r.get("event") == "exit"]
    last = exits[-1] if exits else {}
    return {key: last.get(key) for key in INPUT_COUNTER_KEYS}


def _swerve(*args: str) -> list[str]:
    return [sys.executable, "-m", "companion", *args]


def _start(cmd: list[str], log_path: Path) -> subprocess.Popen:
    log = open(log_path, "w", encoding="utf-8")  # noqa: SIM115 - handed to the child
    try:
        return subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
    finally:
        log.close()


def _stop(proc: subprocess.Popen, grace_s: float = 8.0) -> int:
    """End a child we started, by PID: SIGINT, then SIGKILL after ``grace_s``."""
    if proc.poll() is None:
        try:
            os.kill(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5.0)
    return int(proc.returncode)


class TruthFollower:
    """Follows a growing truth log for progress lines: the latest sample, and the waypoints
    reached so far (in order, within their acceptance radius, as the scorer counts them —
    at sample points only, which is enough for a progress display)."""

    def __init__(self, path: Path) -> None:
        self._path = path
        self._offset = 0
        self._partial = b""
        self.waypoints: list[tuple[float, float, float]] = []
        self.first_scored = 1
        self.reached = 0
        self.latest: dict | None = None

    def poll(self) -> dict | None:
        try:
            with open(self._path, "rb") as f:
                f.seek(self._offset)
                chunk = f.read()
        except OSError:
            return self.latest
        self._offset += len(chunk)
        lines = (self._partial + chunk).split(b"\n")
        self._partial = lines.pop()  # an incomplete last line waits for the next poll
        for raw in lines:
            try:
                obj = json.loads(raw)
            except ValueError:
                continue
            if not isinstance(obj, dict):
                continue
            if obj.get("type") == "header":
                self.first_scored = int(obj.get("first_scored_waypoint", 1))
                self.waypoints = [
                    (w["north_m"], w["east_m"], w.get("acceptance_radius_m") or 50.0)
                    for w in obj.get("waypoints", [])
                ]
            elif obj.get("type") == "sample":
                self.latest = obj
                self._advance(obj)
        return self.latest

    def _advance(self, sample: dict) -> None:
        own = sample.get("own", {})
        n, e = own.get("north_m"), own.get("east_m")
        i = self.first_scored + self.reached
        if n is None or e is None or i >= len(self.waypoints):
            return
        wn, we, radius = self.waypoints[i]
        if math.hypot(wn - n, we - e) <= radius:
            self.reached += 1

    @property
    def waypoints_total(self) -> int:
        return max(0, len(self.waypoints) - self.first_scored)


def progress_line(sample: dict, reached: int, waypoints_total: int) -> str:
    """``t=  42.0 s  GUIDED  waypoints 1/4  nearest intruder  830 m`` from one truth sample."""
    own = sample.get("own", {})
    n, e = own.get("north_m") or 0.0, own.get("east_m") or 0.0
    nearest = None
    for intr in sample.get("intruders", []):
        n_i, e_i = intr.get("north_m"), intr.get("east_m")
        if n_i is None or e_i is None:
            continue
        d = math.hypot(n_i - n, e_i - e)
        nearest = d if nearest is None else min(nearest, d)
    near = "no traffic" if nearest is None else f"nearest intruder {nearest:6.0f} m"
    return (
        f"t={sample.get('t_s', 0.0):6.1f} s  {sample.get('mode', '?'):<7} "
        f"waypoints {reached}/{waypoints_total}  {near}"
    )


def fly_scenario(
    scenario_ref: str,
    scenario_file: Path,
    paths: DemoPaths,
    *,
    speedup: float,
    duration_s: float,
    use_vo: bool = True,
    wall_limit_s: float | None = None,
    progress: Callable[[str], None] | None = None,
    poll_s: float = 0.5,
    signing_key: Path | None = None,
    allow_unsigned: str | None = None,
    lockstep: bool = False,
    companion_kill=None,
    autopilot: str = "ardupilot",
    sitl_params: tuple[str, ...] = (),
    sitl_mode: str | None = None,
) -> FlightOutcome:
    """Fly ``scenario_ref`` with a SITL and a companion process; return how it ended.

    ``scenario_ref`` is what the SITL is given (built-in name or file); ``scenario_file`` is
    the scenario as a file for the companion (zones, origin). ``KeyboardInterrupt`` during
    the flight stops both processes cleanly and is reported as ``ended_by="interrupted"``.
    ``signing_key`` (a key file) and ``allow_unsigned`` are passed to both processes as
    ``--signing-key`` / ``--allow-unsigned``.
    ``companion_kill`` (a :class:`mission.scenario_types.CompanionKill`) kills the companion
    and restarts it (module docstring). ``autopilot`` ``"px4"`` flies ``swerve sitl
    --autopilot px4`` with ``swerve fly --autopilot px4`` (the ArduPlane commands are
    unchanged otherwise). ``sitl_params`` (``NAME=VALUE``) go to the SITL as ``--param``,
    ``sitl_mode`` (a mode name) as ``--mode``.
    """
    paths.out_dir.mkdir(parents=True, exist_ok=True)
    port = free_udp_port()
    sitl_cmd = _swerve(
        "sitl",
        scenario_ref,
        "--mavlink",
        f"udpout:127.0.0.1:{port}",
        "--speedup",
        f"{speedup:g}",
        "--truth",
        str(paths.truth),
    )
    fly_cmd = _swerve(
        "fly",
        "--connect",
        f"udpin:127.0.0.1:{port}",
        "--scenario",
        str(scenario_file),
        "--tlog",
        str(paths.tlog),
        "--log-dir",
        str(paths.out_dir),
        "--takeover",
        "--preplan",
        "--on-complete",
        "loiter",
    )
    if not use_vo:
        fly_cmd.append("--no-vo")
    for cmd in (sitl_cmd, fly_cmd):
        if signing_key is not None:
            cmd += ["--signing-key", str(signing_key)]
        if allow_unsigned is not None:
            cmd += ["--allow-unsigned", allow_unsigned]
    if lockstep:
        sitl_cmd.append("--lockstep")
        fly_cmd.append("--lockstep")
    if autopilot != "ardupilot":
        sitl_cmd += ["--autopilot", autopilot]
        fly_cmd += ["--autopilot", autopilot]
    for param in sitl_params:
        sitl_cmd += ["--param", param]
    if sitl_mode is not None:
        sitl_cmd += ["--mode", sitl_mode]
    if wall_limit_s is None:
        wall_limit_s = 30.0 + 2.0 * duration_s / max(speedup, 1e-3)
        if lockstep:  # as fast as the companion and the machine allow, up to the speedup
            wall_limit_s = max(wall_limit_s, 60.0 + duration_s)
    t0 = time.monotonic()
    fly = _start(fly_cmd, paths.fly_log)
    sitl = None
    ended_by = "wall-timeout"
    try:
        # the companion plans its initial path before the aircraft exists: no sim time
        # passes while the offline paths through the no-fly zones are computed
        # (plus, on a fresh install, the one-off compile of the kernels: READY_EXTRA_S more)
        while fly.poll() is None and time.monotonic() - t0 < wall_limit_s + READY_EXTRA_S:
            if "initial path ready" in paths.fly_log.read_text(errors="replace"):
                break
            time.sleep(0.1)
        if progress is not None:
            progress(f"companion ready after {time.monotonic() - t0:.1f} s; starting the SITL")
        sitl = _start(sitl_cmd, paths.sitl_log)
        t_flight = time.monotonic()  # the flight's wall limit runs from the SITL's start
        next_progress = t_flight
        follower = TruthFollower(paths.truth)
        killer = _Killer(companion_kill, paths, fly_cmd) if companion_kill is not None else None
        step_s = min(poll_s, 0.02) if killer is not None else poll_s
        while time.monotonic() - t_flight < wall_limit_s:
            if killer is not None:
                fly = killer.step(follower.poll(), fly, progress)
            if fly is not None and fly.poll() is not None and (killer is None or killer.idle):
                ended_by = "companion-exit"
                break
            if sitl.poll() is not None:
                ended_by = "sitl-exit"
                break
            now = time.monotonic()
            if progress is not None and now >= next_progress:
                sample = follower.poll()
                if sample is not None:
                    progress(progress_line(sample, follower.reached, follower.waypoints_total))
                next_progress = now + 2.0
            time.sleep(step_s)
    except KeyboardInterrupt:
        ended_by = "interrupted"
    finally:
        fly_rc = _stop(fly) if fly is not None else None
        sitl_rc = _stop(sitl) if sitl is not None else None
    return FlightOutcome(ended_by, fly_rc, sitl_rc, time.monotonic() - t0)


def restart_command(fly_cmd: list[str], paths: DemoPaths) -> list[str]:
    """The restarted companion's command: the first one's, without ``--preplan`` (it plans
    from where the aircraft is), logging under ``restart/``."""
    cmd = [arg for arg in fly_cmd if arg != "--preplan"]
    for flag, value in (
        ("--tlog", paths.restart_dir / "fly.tlog"),
        ("--log-dir", paths.restart_dir),
    ):
        cmd[cmd.index(flag) + 1] = str(value)
    return cmd


class _Killer:
    """The companion kill and restart on vehicle time (module docstring). State: the phase
    (``armed`` -> ``killed`` -> ``idle``) and the restart time."""

    def __init__(self, kill, paths: DemoPaths, fly_cmd: list[str]) -> None:
        self.kill = kill
        self.paths = paths
        self.fly_cmd = fly_cmd
        self.phase = "armed"
        self.restart_at_s: float | None = None

    @property
    def idle(self) -> bool:
        return self.phase == "idle"

    def _event(self, t_s: float, phase: str, pid: int) -> None:
        record = {"t_s": t_s, "what": "fault", "fault": "companion_kill", "phase": phase}
        record["pid"] = pid
        with open(self.paths.faults_log, "a", encoding="utf-8") as f:
            f.write(json.dumps(record) + "\n")

    def step(self, sample: dict | None, fly, progress) -> subprocess.Popen | None:
        """Kill or restart when the truth log's time has come; returns the companion now."""
        t = None if sample is None else sample.get("t_s")
        if t is None:
            return fly
        if self.phase == "armed" and t >= self.kill.at_s:
            if fly.poll() is None:
                os.kill(fly.pid, signal.SIGKILL)
                fly.wait(timeout=5.0)
            self._event(t, "start", fly.pid)
            if progress is not None:
                progress(f"t={t:6.1f} s  fault: companion killed (SIGKILL, pid {fly.pid})")
            if self.kill.restart_after_s is None:
                self.phase = "idle"
                return None
            self.phase = "killed"
            self.restart_at_s = t + self.kill.restart_after_s
            return None
        if self.phase == "killed" and t >= self.restart_at_s:
            self.paths.restart_dir.mkdir(parents=True, exist_ok=True)
            fly = _start(restart_command(self.fly_cmd, self.paths), self.paths.restart_fly_log)
            self._event(t, "end", fly.pid)
            if progress is not None:
                progress(f"t={t:6.1f} s  fault: companion restarted (pid {fly.pid})")
            self.phase = "idle"
        return fly
