"""Flight-test harness for `swerve fly` against `swerve sitl`: real processes over loopback UDP on
free ports, cleaned up by PID even on failure; tlog analysis on vehicle time.

Flights are lockstep by default (both processes get ``--lockstep``: the same flight at any
machine load, ``speedup`` a cap); ``Flight(..., lockstep=False)`` flies free-running, paced by
the wall clock — for what lockstep cannot show (the aircraft flying on without its companion)
and to keep the real-time path tested."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.demo.run import free_udp_port
from companion.logs import read_tlog

REPO = mavlink.MAV_CMD_DO_REPOSITION
HEADING = mavlink.MAV_CMD_GUIDED_CHANGE_HEADING


def _die_with_parent() -> None:
    """Linux: the child gets SIGTERM if the test process dies (even by SIGKILL)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class Flight:
    """One SITL + one companion. Use as a context manager: every process it started is
    terminated (then killed) by PID on exit, whatever happened."""

    def __init__(
        self,
        workdir: Path,
        scenario: str,
        speedup: float = 10.0,
        gcs: bool = False,
        lockstep: bool = True,
    ):
        self.dir = Path(workdir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.scenario = scenario
        self.speedup = speedup
        self.lockstep = lockstep
        self.port = free_udp_port()
        self.gcs_port = free_udp_port() if gcs else None
        self.truth = self.dir / "truth.jsonl"
        self.tlog = self.dir / "fly.tlog"
        self.procs: list[subprocess.Popen] = []
        self.sitl: subprocess.Popen | None = None
        self.fly: subprocess.Popen | None = None

    def __enter__(self) -> Flight:
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()

    def _spawn(self, args: list[str], name: str) -> subprocess.Popen:
        out = open(self.dir / f"{name}.stderr", "w")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen(
            [sys.executable, "-m", "companion", *args],
            stdout=subprocess.DEVNULL,
            stderr=out,
            start_new_session=True,
            preexec_fn=_die_with_parent,
        )
        proc._log = out  # type: ignore[attr-defined]
        self.procs.append(proc)
        return proc

    def start_sitl(self, duration_s: float | None = None, mode: str | None = None) -> None:
        args = ["sitl", self.scenario, "--mavlink", f"udpin:127.0.0.1:{self.port}"]
        if mode is not None:
            args += ["--mode", mode]
        if self.gcs_port is not None:
            args += ["--mavlink", f"udpin:127.0.0.1:{self.gcs_port}"]
        args += ["--speedup", str(self.speedup), "--truth", str(self.truth)]
        if duration_s is not None:
            args += ["--duration", str(duration_s)]
        if self.lockstep:
            args.append("--lockstep")
        self.sitl = self._spawn(args, "sitl")

    def start_fly(self, *extra: str, port: int | None = None) -> None:
        args = [
            "fly",
            "--connect",
            f"udpout:127.0.0.1:{port or self.port}",
            "--log-dir",
            str(self.dir),
            "--heartbeat-timeout",
            "30",
            *(["--lockstep"] if self.lockstep else []),
            *extra,
        ]
        self.fly = self._spawn(args, "fly")

    def wait_fly(self, timeout_s: float) -> int | None:
        try:
            return self.fly.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, proc: subprocess.Popen | None, sig: int = signal.SIGTERM) -> None:
        if proc is None or proc.poll() is not None:
            return
        try:
            os.kill(proc.pid, sig)
            proc.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(10)

    def stop_all(self) -> None:
        for proc in reversed(self.procs):
            self.stop(proc)
            proc._log.close()  # type: ignore[attr-defined]

    def stderr(self, name: str) -> str:
        return (self.dir / f"{name}.stderr").read_text()


def setpoint_vehicle_times(tlog: Path) -> np.ndarray:
    """Vehicle time (s) of every setpoint the companion sent: the time_boot_ms of the latest
    GLOBAL_POSITION_INT received before it, from the tlog."""
    t_vehicle = None
    out = []
    for _, msg in read_tlog(tlog):
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT" and msg.get_srcComponent() == 1:
            t_vehicle = msg.time_boot_ms * 1e-3
        elif kind == "COMMAND_INT" and msg.command in (REPO, HEADING) and t_vehicle is not None:
            out.append(t_vehicle)
    return np.array(out)


def wait_for(predicate, timeout_s: float, poll_s: float = 0.2) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(poll_s)
    return False


def wait_for_sim_time(
    truth: Path, t_s: float, stall_s: float = 60.0, cap_s: float = 900.0, poll_s: float = 0.5
) -> bool:
    """Wait until the truth log's sim time passes ``t_s``. A slow sim is not a failure: this
    fails only when the sim time has not advanced for ``stall_s`` wall seconds (the flight
    stopped) or after ``cap_s`` wall seconds in all (a runaway wait)."""
    start = last_move = time.monotonic()
    last = sim_time_s(truth)
    while True:
        now_t = sim_time_s(truth)
        if now_t is not None and now_t > t_s:
            return True
        now = time.monotonic()
        if now_t != last:
            last, last_move = now_t, now
        if now - last_move > stall_s or now - start > cap_s:
            return False
        time.sleep(poll_s)


def sim_time_s(truth: Path) -> float | None:
    """The latest sim time in a truth log being written (None before the first sample)."""
    import json

    try:
        with open(truth, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(f.tell() - 8192, 0))
            data = f.read()
    except FileNotFoundError:
        return None
    for line in reversed(data.splitlines()):
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if rec.get("type") == "sample":
            return float(rec["t_s"])
    return None


class UdpRelay:
    """A loopback UDP relay between the companion (``udpout`` to :attr:`port`) and the SITL
    (``udpin`` at ``target_port``) that can black out the link both ways (``blocked``)."""

    def __init__(self, target_port: int) -> None:
        import threading

        self.target = ("127.0.0.1", target_port)
        self.sock_front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock_front.bind(("127.0.0.1", 0))
        self.port = self.sock_front.getsockname()[1]
        self.sock_back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock_back.bind(("127.0.0.1", 0))
        self.client = None
        self.blocked = False
        self.dropped = 0
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import select

        while not self._stop:
            ready, _, _ = select.select([self.sock_front, self.sock_back], [], [], 0.05)
            for s in ready:
                data, addr = s.recvfrom(65536)
                if self.blocked:
                    self.dropped += 1
                    continue
                if s is self.sock_front:
                    self.client = addr
                    self.sock_back.sendto(data, self.target)
                elif self.client is not None:
                    self.sock_front.sendto(data, self.client)

    def close(self) -> None:
        self._stop = True
        self._thread.join(2.0)
        self.sock_front.close()
        self.sock_back.close()
