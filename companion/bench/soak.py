"""``swerve bench soak [--json] [--duration-s S] [--quick]``: a long flight of the real processes.

What it does: writes a soak scenario (:func:`soak_scenario`, the ordinary scenario format) — a
racetrack flown lap after lap for the whole duration, with a new intruder every
``intruder_every_s`` (5 s) of vehicle time crossing the track from a seeded random bearing and
leaving sensing range again (``disappear_s`` when it is ~3 km past) — and flies it with real
``swerve fly --preplan --lockstep`` and ``swerve sitl --lockstep --speedup 0`` processes on
loopback UDP, until the SITL's truth log reaches ``duration_s`` of vehicle time (default 3600).
Then both get SIGTERM (the companion first) and the logs are checked.

Why lockstep at full speed: an hour of vehicle time in minutes on a shared machine, and a run
that does not depend on the load beside it, so a setpoint gap or a growing process is the
software's, never the scheduler's; the real-time path has its own flight test.

Output (one JSON object): ``vehicle_s`` flown, ``wall_s``; ``rss_mb`` samples of both processes
(``[vehicle_s, fly MB, sitl MB]`` every ``sample_s`` wall seconds); ``fly_rss_growth_pct`` and
``sitl_rss_growth_pct``: resident memory at the end against right after warm-up (the first
``warmup_fraction`` of the vehicle time), mean of the three samples at each end;
``max_setpoint_gap_s`` (vehicle time between consecutive setpoints from the first to the last,
from the tlog: each setpoint stamped with the latest GLOBAL_POSITION_INT before it);
``replan_ms_p50/p99`` (planner log ``latency_ms``); ``exceptions`` (``Traceback`` count in both
processes' logs); ``intruders_flown``; ``data``: the tlog parses to its last byte with pymavlink
(``tlog_bad`` = BAD_DATA frames, ``tlog_complete``), the truth log reads with no truncated line
and reaches ``duration_s``, every planner-log line is JSON and the last is the ``exit`` record;
``return_codes`` of both after SIGTERM; ``targets`` and ``pass``.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["describe", "run", "soak_scenario"]

TARGETS = {
    "vehicle_s_min": 3600.0,
    "rss_growth_pct_max": 10.0,
    "max_setpoint_gap_s_max": 0.5,
    "exceptions_max": 0,
}

_LAP = [(0.0, 0.0), (1800.0, 0.0), (1800.0, 1200.0), (0.0, 1200.0)]  # racetrack corners (N, E)


def soak_scenario(
    duration_s: float,
    *,
    intruder_every_s: float = 5.0,
    seed: int = 13,
    airspeed_m_s: float = 23.0,
) -> dict:
    """The soak scenario as a dict in the scenario file format (YAML-compatible JSON).

    Laps of the racetrack (6 km, ~270 s) to outlast ``duration_s`` plus a margin; from t = 5 s
    an intruder every ``intruder_every_s``: it starts 2.5 km from the track's centre on a
    random bearing, flies through a random point within 700 m of the centre at 18–28 m/s, at
    the ownship's altitude or 20 / 60 m above or below, and disappears 6 km of flight later
    (well out of the 1.5 km sensing range). Deterministic for a seed.
    """
    rng = np.random.default_rng(seed)
    perimeter = 2 * (1800.0 + 1200.0)
    laps = int(math.ceil((duration_s + 600.0) * airspeed_m_s / perimeter)) + 1
    mission = [{"north_m": 0.0, "east_m": 0.0, "yaw_deg": 0.0}]
    for _ in range(laps):
        for n, e in _LAP[1:] + _LAP[:1]:
            mission.append({"north_m": n, "east_m": e})
    centre = (900.0, 600.0)
    traffic = []
    t = 5.0
    i = 0
    while t < duration_s + 120.0:
        bearing = rng.uniform(0, 2 * math.pi)
        aim = centre[0] + rng.uniform(-700, 700), centre[1] + rng.uniform(-700, 700)
        start = centre[0] + 2500 * math.cos(bearing), centre[1] + 2500 * math.sin(bearing)
        speed = rng.uniform(18, 28)
        dn, de = aim[0] - start[0], aim[1] - start[1]
        norm = math.hypot(dn, de)
        alt = 120.0 + float(rng.choice([0.0, 0.0, 20.0, -20.0, 60.0, -60.0]))
        traffic.append(
            {
                "icao": 0xB00000 + i,
                "callsign": f"SOAK{i % 10000:04d}",
                "appear_s": round(t, 1),
                "disappear_s": round(t + 6000.0 / speed, 1),
                "start": {
                    "north_m": round(start[0], 1),
                    "east_m": round(start[1], 1),
                    "alt_m": alt,
                },
                "velocity": {
                    "north_m_s": round(speed * dn / norm, 2),
                    "east_m_s": round(speed * de / norm, 2),
                    "up_m_s": 0.0,
                },
            }
        )
        t += intruder_every_s
        i += 1
    return {
        "version": 1,
        "name": "soak",
        "description": f"soak: racetrack laps, a new intruder every {intruder_every_s:g} s",
        "origin": {"lat_deg": -19.87, "lon_deg": -43.96, "alt_amsl_m": 850},
        "aircraft": {
            "model": "J3Cub",
            "airspeed_m_s": airspeed_m_s,
            "min_turn_radius_m": 100,
            "safe_radius_m": 50,
        },
        "altitude_m": 120,
        "mission": mission,
        "no_fly_zones": [],
        "traffic": traffic,
        "sensing": {"range_m": 1500, "adsb_rate_hz": 2},
        "wind": {"north_m_s": 0, "east_m_s": 0},
        "duration_s": float(duration_s + 600.0),
    }


def _rss_mb(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _latest_t(truth: Path) -> float | None:
    try:
        with open(truth, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(f.tell() - 16384, 0))
            data = f.read()
    except OSError:
        return None
    for line in reversed(data.splitlines()):
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if rec.get("type") == "sample":
            return float(rec["t_s"])
    return None


def _stop(proc: subprocess.Popen, timeout_s: float = 30.0) -> int:
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(10)
    return int(proc.returncode)


def _tlog_check(path: Path) -> dict:
    """The tlog parsed to its end (:func:`companion.logs.audit_tlog`) and the setpoint gaps."""
    from companion.logs import audit_tlog

    audit = audit_tlog(path)
    sp = audit["setpoint_times_s"]
    gaps = np.diff(np.array(sp)) if len(sp) > 1 else np.array([math.inf])
    return {
        "tlog_frames": audit["frames"],
        "tlog_bad": audit["bad"],
        "tlog_complete": audit["complete"],
        "setpoints": len(sp),
        "max_setpoint_gap_s": round(float(gaps.max()), 3),
    }


def _planner_check(path: Path) -> tuple[dict, list[float]]:
    lines = path.read_text(encoding="utf-8").splitlines()
    records, bad = [], 0
    for line in lines:
        try:
            records.append(json.loads(line))
        except ValueError:
            bad += 1
    lat = [r["latency_ms"] for r in records if "latency_ms" in r and "event" not in r]
    last = records[-1] if records else {}
    info = {
        "planner_lines": len(lines),
        "planner_bad_lines": bad,
        "planner_complete": bad == 0 and last.get("event") == "exit",
        "replans": len(lat),
    }
    return info, lat


def _growth(samples: list[list[float]], column: int, warm_until_s: float) -> float | None:
    after = [s for s in samples if s[0] >= warm_until_s and s[column] is not None]
    if len(after) < 6:
        return None
    start = float(np.mean([s[column] for s in after[:3]]))
    end = float(np.mean([s[column] for s in after[-3:]]))
    return round(100.0 * (end - start) / start, 2)


def run(
    quick: bool = False,
    duration_s: float | None = None,
    out_dir: str | Path | None = None,
    sample_s: float = 0.5,
    warmup_fraction: float = 0.1,
) -> dict:
    """Fly the soak (module docstring); ``quick``: 120 s of vehicle time."""
    from companion.demo.run import free_udp_port
    from mission.scenario import load_scenario
    from mission.truth import read_truth_log

    if duration_s is None:
        duration_s = 120.0 if quick else 3600.0
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"--duration-s must be > 0, got {duration_s}")
    base = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="swerve-soak-"))
    base.mkdir(parents=True, exist_ok=True)
    scenario_path = base / "soak.yaml"
    scenario_path.write_text(json.dumps(soak_scenario(duration_s)) + "\n")  # JSON is YAML
    scenario = load_scenario(scenario_path)  # the strict schema: the soak is a valid scenario
    truth, tlog, plog = base / "truth.jsonl", base / "fly.tlog", base / "planner.jsonl"
    port = free_udp_port()
    py = [sys.executable, "-m", "companion"]
    fly_cmd = py + [
        "fly",
        "--connect",
        f"udpin:127.0.0.1:{port}",
        "--scenario",
        str(scenario_path),
        "--tlog",
        str(tlog),
        "--log-dir",
        str(base),
        "--takeover",
        "--preplan",
        "--lockstep",
    ]
    sitl_cmd = py + [
        "sitl",
        str(scenario_path),
        "--mavlink",
        f"udpout:127.0.0.1:{port}",
        "--speedup",
        "0",
        "--lockstep",
        "--truth",
        str(truth),
    ]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    t0 = time.monotonic()
    samples: list[list[float]] = []
    procs: list[subprocess.Popen] = []
    logs = {name: open(base / f"{name}.log", "w", encoding="utf-8") for name in ("fly", "sitl")}  # noqa: SIM115
    try:
        fly = subprocess.Popen(
            fly_cmd, stdout=logs["fly"], stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
        procs.append(fly)
        while fly.poll() is None and time.monotonic() - t0 < 300:
            if "initial path ready" in (base / "fly.log").read_text(errors="replace"):
                break
            time.sleep(0.2)
        sitl = subprocess.Popen(
            sitl_cmd, stdout=logs["sitl"], stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
        procs.append(sitl)
        wall_limit = 300.0 + 4.0 * duration_s
        last_t, last_progress = 0.0, time.monotonic()
        while time.monotonic() - t0 < wall_limit:
            if fly.poll() is not None or sitl.poll() is not None:
                break
            t_v = _latest_t(truth)
            if t_v is not None:
                samples.append([t_v, _rss_mb(fly.pid), _rss_mb(sitl.pid)])
                if t_v > last_t:
                    last_t, last_progress = t_v, time.monotonic()
                if t_v >= duration_s:
                    break
            if time.monotonic() - last_progress > 120.0:
                break  # vehicle time stopped: report what there is
            time.sleep(sample_s)
        rc_fly = _stop(fly)
        rc_sitl = _stop(sitl)
    finally:
        for proc in procs:
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait(10)
        for f in logs.values():
            f.close()
    wall = time.monotonic() - t0
    log = read_truth_log(truth)
    vehicle_s = float(log.t_s[-1]) if len(log.t_s) else 0.0
    exceptions = sum(
        (base / f"{name}.log").read_text(errors="replace").count("Traceback")
        for name in ("fly", "sitl")
    )
    tl = _tlog_check(tlog)
    pl, lat = _planner_check(plog)
    warm = warmup_fraction * vehicle_s
    fly_growth = _growth(samples, 1, warm)
    sitl_growth = _growth(samples, 2, warm)
    data = {
        **{k: tl[k] for k in ("tlog_frames", "tlog_bad", "tlog_complete")},
        "truth_samples": len(log.t_s),
        "truth_truncated_lines": int(log.truncated_lines),
        "truth_complete": int(log.truncated_lines) == 0 and vehicle_s >= duration_s - 1.0,
        **pl,
    }
    result = {
        "bench": "soak",
        "duration_s": duration_s,
        "vehicle_s": round(vehicle_s, 1),
        "wall_s": round(wall, 1),
        "mode": "lockstep, speedup 0 (as fast as the companion allows)",
        "intruders_flown": sum(1 for s in scenario.traffic if s.appear_s <= vehicle_s),
        "out_dir": str(base),
        "rss_mb": [[round(t, 1), f and round(f, 1), s and round(s, 1)] for t, f, s in samples],
        "fly_rss_mb_end": samples[-1][1] if samples else None,
        "sitl_rss_mb_end": samples[-1][2] if samples else None,
        "warmup_s": round(warm, 1),
        "fly_rss_growth_pct": fly_growth,
        "sitl_rss_growth_pct": sitl_growth,
        "max_setpoint_gap_s": tl["max_setpoint_gap_s"],
        "setpoints": tl["setpoints"],
        "replan_ms_p50": round(float(np.percentile(lat, 50)), 3) if lat else None,
        "replan_ms_p99": round(float(np.percentile(lat, 99)), 3) if lat else None,
        "exceptions": exceptions,
        "return_codes": {"fly": rc_fly, "sitl": rc_sitl},
        "data": data,
        "targets": dict(TARGETS, vehicle_s_min=duration_s),
    }
    complete = data["tlog_complete"] and data["truth_complete"] and data["planner_complete"]
    growth_ok = all(g is not None and g <= TARGETS["rss_growth_pct_max"] for g in (fly_growth,))
    result["data_complete"] = bool(complete)
    result["pass"] = bool(
        vehicle_s >= duration_s - 1.0
        and growth_ok
        and tl["max_setpoint_gap_s"] <= TARGETS["max_setpoint_gap_s_max"]
        and exceptions == 0
        and complete
        and rc_fly == 0
        and rc_sitl == 0
    )
    return result


def describe(result: dict) -> str:
    d = result["data"]
    return (
        f"soak: {result['vehicle_s']:.0f} s vehicle time in {result['wall_s']:.0f} s wall "
        f"({result['intruders_flown']} intruders); RSS growth after warm-up: fly "
        f"{result['fly_rss_growth_pct']} %, sitl {result['sitl_rss_growth_pct']} % "
        f"(end {result['fly_rss_mb_end']} / {result['sitl_rss_mb_end']} MB); max setpoint gap "
        f"{result['max_setpoint_gap_s']} s; replan p50/p99 {result['replan_ms_p50']}/"
        f"{result['replan_ms_p99']} ms; exceptions {result['exceptions']}; tlog complete "
        f"{d['tlog_complete']}, truth complete {d['truth_complete']}, planner log complete "
        f"{d['planner_complete']}; rc {result['return_codes']}; "
        f"{'PASS' if result['pass'] else 'FAIL'} (logs in {result['out_dir']})"
    )
