"""Campaign jobs and result rows: what one (encounter, arm) run is given and what it records.

A :class:`Job` carries everything a worker needs (the scenario file's text, not its path, so a
worker on another machine can run it). :func:`run_job` flies it in the kinematic loop and
returns its row: a flat JSON-able dict with the encounter's identity and descriptors, the arm,
the sim, every ``mission.scoring`` summary key (:data:`SUMMARY_FIELDS`), the replan latency
percentiles, ``max_deviation_m`` and the wall time. A run that raises gives a row with
``error`` set (and no outcome), so a campaign never loses track of a pair.

:class:`RowFile` is ``rows.jsonl``: appended one whole line per row (a single write, then
flush), so an interrupted campaign leaves only complete lines; reading ignores a torn last line
(a killed process) and keeps the last row of each (encounter, arm). Rows are deterministic
except :data:`WALL_FIELDS`.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mission.scoring import SUMMARY_KEYS

__all__ = ["Job", "run_job", "run_jobs", "RowFile", "SUMMARY_FIELDS", "WALL_FIELDS", "row_key"]

#: the scoring summary keys a row copies (the DESIGN.md keys and the zone clearance)
SUMMARY_FIELDS = tuple(k for k in SUMMARY_KEYS if k not in ("scenario",)) + ("min_nfz_clearance_m",)
#: fields that measure the machine, not the flight: they differ between repeats
WALL_FIELDS = ("wall_s", "wall_seconds", "replan_ms_p50", "replan_ms_p99")


@dataclass(frozen=True)
class Job:
    encounter: str  # encounter id
    seed: int | None  # None: a given scenario file, not a draw
    index: int
    arm: str
    sim: str
    run_seed: int  # the planner's seed
    scenario_text: str
    scenario_file: str  # where the encounter is written (for the replay command)
    descriptors: dict = field(default_factory=dict)

    @property
    def key(self) -> tuple[str, str]:
        return (self.encounter, self.arm)


def row_key(row: dict) -> tuple[str, str]:
    return (row["encounter"], row["arm"])


def _base_row(job: Job) -> dict[str, Any]:
    return {
        "encounter": job.encounter,
        "seed": job.seed,
        "index": job.index,
        "arm": job.arm,
        "sim": job.sim,
        "run_seed": job.run_seed,
        "scenario_file": job.scenario_file,
        **job.descriptors,
    }


def outcome_row(job: Job, summary: dict, replan_ms, max_dev_m: float, wall_s: float) -> dict:
    """The row of a finished run (``summary``: ``mission.scoring.score``'s dict)."""
    row = _base_row(job)
    for k in SUMMARY_FIELDS:
        row[k] = summary.get(k)
    ms = np.asarray(replan_ms if replan_ms is not None else [], dtype=float)
    if ms.size:
        row["replan_ms_p50"] = float(np.percentile(ms, 50))
        row["replan_ms_p99"] = float(np.percentile(ms, 99))
    row["max_deviation_m"] = float(max_dev_m)
    row["wall_s"] = float(wall_s)
    row["error"] = None
    return row


def error_row(job: Job, message: str, wall_s: float) -> dict:
    row = _base_row(job)
    row["error"] = message
    row["wall_s"] = float(wall_s)
    return row


def describe_error(exc: BaseException) -> str:
    """``Type: message (at file:line in function)``, the place being the innermost frame of
    Swerve's own code (else the innermost frame): where to look when a replay reproduces it."""
    import traceback

    frames = traceback.extract_tb(exc.__traceback__)
    root = Path(__file__).resolve().parents[2]  # the checkout, or site-packages
    packages = [root / p for p in ("companion", "mission", "fdm")]
    own = [f for f in frames if any(Path(f.filename).resolve().is_relative_to(p) for p in packages)]
    where = ""
    if own or frames:
        f = (own or frames)[-1]
        path = Path(f.filename).resolve()
        name = path.relative_to(root) if path.is_relative_to(root) else path.name
        where = f" (at {name}:{f.lineno} in {f.name})"
    return f"{type(exc).__name__}: {exc}{where}"


def run_job(job: Job) -> dict:
    """Fly one kinematic job; its row (an ``error`` row if the run raised)."""
    from companion.campaign.arms import fly_kinematic
    from mission.scenario import parse_scenario_text

    t0 = time.perf_counter()
    try:
        base = Path(job.scenario_file).parent if Path(job.scenario_file).is_absolute() else None
        scenario = parse_scenario_text(job.scenario_text, job.scenario_file, base)
        out = fly_kinematic(scenario, job.arm, job.run_seed)
    except Exception as exc:  # noqa: BLE001 - recorded in the row, the campaign goes on
        return error_row(job, describe_error(exc), time.perf_counter() - t0)
    return outcome_row(
        job, out.summary, out.replan_ms, out.max_deviation_m, time.perf_counter() - t0
    )


def run_jobs(jobs: list[Job]) -> list[dict]:
    """A batch of jobs, in order (what one Ray task runs)."""
    return [run_job(j) for j in jobs]


class RowFile:
    """``rows.jsonl`` of a campaign directory (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def read(self) -> list[dict]:
        """The rows, the last one of each (encounter, arm) pair, in file order."""
        if not self.path.exists():
            return []
        rows: dict[tuple[str, str], dict] = {}
        lines = self.path.read_bytes().split(b"\n")
        for n, raw in enumerate(lines):
            if not raw.strip():
                continue
            try:
                row = json.loads(raw)
            except ValueError:
                if n == len(lines) - 1:  # a torn last line: the run that wrote it died
                    continue
                raise ValueError(f"{self.path}: line {n + 1} is not JSON") from None
            rows.pop(row_key(row), None)
            rows[row_key(row)] = row
        return list(rows.values())

    def repair(self) -> None:
        """Drop a torn last line (no newline at the end), so appends start on a new line."""
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            keep = data[: data.rfind(b"\n") + 1]
            self.path.write_bytes(keep)

    def open(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        return _Appender(self.path)


def _finite(value: Any) -> Any:
    """JSON has no inf/NaN: a non-finite float is written as null."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


class _Appender:
    def __init__(self, path: Path) -> None:
        self._f = open(path, "ab")  # noqa: SIM115 - closed in close()

    def write(self, row: dict) -> None:
        clean = {k: _finite(v) for k, v in row.items()}
        self._f.write((json.dumps(clean, sort_keys=True, allow_nan=False) + "\n").encode())
        self._f.flush()
        os.fsync(self._f.fileno())

    def write_all(self, rows: Iterable[dict]) -> None:
        for r in rows:
            self.write(r)

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
