"""The companion's logs: a standard .tlog, the planner log and the one-line status.

- :class:`TlogWriter`: pymavlink's telemetry-log format — for every frame, an 8-byte
  big-endian timestamp (µs since the UNIX epoch, wall time) followed by the raw MAVLink frame;
  readable by ``mavlogdump.py`` and MAVExplorer. Written by the link for every frame sent and
  every valid frame received. Flushed by :meth:`TlogWriter.flush` (the runner calls it every
  loop) and on :meth:`close`.
- :class:`PlannerLog`: JSON Lines, one object per replan (vehicle time, feasible, cost, latency,
  intruders considered, ...), flushed after every line.
- :func:`status_line`: the ~1 Hz human status for stderr (mode, leg, nearest intruder, last
  replan ms).
State: open files only. Time stamps are passed in.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import IO

__all__ = [
    "PlannerLog",
    "TlogWriter",
    "audit_tlog",
    "read_planner_log",
    "read_tlog",
    "status_line",
]

_STAMP = struct.Struct(">Q")


class _LogFile:
    """A log written to a path (created with its parent directories, owned: closed here) or to
    a file object the caller owns (flushed, not closed)."""

    def __init__(self, path_or_file: str | Path | IO, mode: str) -> None:
        if isinstance(path_or_file, str | Path):
            Path(path_or_file).parent.mkdir(parents=True, exist_ok=True)
            encoding = None if "b" in mode else "utf-8"
            self._file = open(path_or_file, mode, encoding=encoding)  # noqa: SIM115 - close()
            self._owned = True
        else:
            self._file = path_or_file
            self._owned = False

    def close(self) -> None:
        if self._file.closed:
            return
        self._file.flush()
        if self._owned:
            self._file.close()


class TlogWriter(_LogFile):
    """Append-only .tlog writer: ``write(frame_bytes, wall_time_s)``."""

    def __init__(self, path_or_file: str | Path | IO[bytes]) -> None:
        super().__init__(path_or_file, "wb")
        self.frames = 0

    def write(self, frame: bytes, wall_time_s: float) -> None:
        if self._file.closed:
            return
        self._file.write(_STAMP.pack(int(wall_time_s * 1e6)) + bytes(frame))
        self.frames += 1

    def flush(self) -> None:
        if not self._file.closed:
            self._file.flush()


def read_tlog(path: str | Path):
    """Read a .tlog back with pymavlink: list of (wall_time_s, message)."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(
        str(path), dialect="ardupilotmega", robust_parsing=True, notimestamps=False
    )
    out = []
    try:
        while True:
            msg = conn.recv_msg()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            out.append((float(msg._timestamp), msg))
    finally:
        conn.close()
    return out


def audit_tlog(path: str | Path) -> dict:
    """Read a whole .tlog with pymavlink (the soak's "data lost" check): ``frames`` (valid),
    ``bad`` (BAD_DATA), ``complete`` (no bad frame and every byte consumed) and
    ``setpoint_times_s``: the vehicle time of each guided setpoint the companion sent (the
    time_boot_ms of the latest autopilot GLOBAL_POSITION_INT before it)."""
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    setpoints = (mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_CMD_GUIDED_CHANGE_HEADING)
    conn = mavutil.mavlink_connection(
        str(path), dialect="ardupilotmega", robust_parsing=True, notimestamps=False
    )
    frames = bad = 0
    t_vehicle = None
    times: list[float] = []
    try:
        while True:
            msg = conn.recv_msg()
            if msg is None:
                break
            kind = msg.get_type()
            if kind == "BAD_DATA":
                bad += 1
                continue
            frames += 1
            if kind == "GLOBAL_POSITION_INT" and msg.get_srcComponent() == 1:
                t_vehicle = msg.time_boot_ms * 1e-3
            elif kind == "COMMAND_INT" and msg.command in setpoints and t_vehicle is not None:
                times.append(t_vehicle)
        consumed = conn.f.tell()
    finally:
        conn.close()
    size = Path(path).stat().st_size
    return {
        "frames": frames,
        "bad": bad,
        "complete": bad == 0 and consumed == size,
        "setpoint_times_s": times,
    }


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "item"):  # numpy scalar
        return _clean(value.item())
    return value


class PlannerLog(_LogFile):
    """JSON Lines planner log, one line per replan, flushed per line."""

    def __init__(self, path_or_file: str | Path | IO[str]) -> None:
        super().__init__(path_or_file, "w")
        self.lines = 0

    def write(self, record: dict) -> None:
        if self._file.closed:
            return
        self._file.write(json.dumps(_clean(record), separators=(",", ":")) + "\n")
        self._file.flush()
        self.lines += 1


def read_planner_log(path: str | Path) -> list[dict]:
    """The records of a planner log (missing file: none); a truncated line is skipped."""
    records = []
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                try:
                    obj = json.loads(line)
                except ValueError:
                    continue  # a line cut short by a hard stop
                if isinstance(obj, dict):
                    records.append(obj)
    except OSError:
        pass
    return records


def status_line(
    *,
    time_s: float,
    mode: str,
    phase: str,
    leg: int | None,
    legs: int | None,
    nearest_m: float | None,
    nearest_icao: int | None,
    replan_ms: float | None,
    setpoints: int,
) -> str:
    """One human line: ``t=12.3s GUIDED active leg 2/4 nearest A00001 812m replan 6.1ms``."""
    leg_txt = f"leg {leg}/{legs}" if leg is not None and legs is not None else "leg -"
    if nearest_m is None:
        near = "no traffic"
    else:
        near = f"nearest {nearest_icao:06X} {nearest_m:.0f}m"
    replan = f"replan {replan_ms:.1f}ms" if replan_ms is not None else "replan -"
    return f"t={time_s:.1f}s {mode} {phase} {leg_txt} {near} {replan} sp={setpoints}"
