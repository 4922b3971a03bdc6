"""``swerve campaign run``: plan the (encounter, arm) jobs, run them on a backend, write rows.

Inputs: a model and (count, seed), or a set of scenario files; the arms; the sim; the backend.
Outputs, in the campaign directory: ``campaign.json`` (what was asked), ``encounters/<id>.yaml``
(every encounter as a scenario file, written when its jobs are handed out: a model's
encounters are drawn lazily, :func:`plan_campaign`) and ``rows.jsonl``
(:class:`companion.campaign.rows.RowFile`), one row written and flushed as each job finishes,
in completion order.

Backends: ``local`` — a pool of ``workers`` spawned processes, one included
(:mod:`companion.campaign.pool`: SIGINT ignored in the workers, so Ctrl-C reaches only this
process, which terminates them and returns, every row already written whole; a worker that
dies, e.g. out of memory, costs its job an error row, not the campaign); ``ray``
(:mod:`companion.campaign.ray_backend`); ``--sim sitl`` runs its own pool of ``swerve demo``
processes (:mod:`companion.campaign.sitl`). ``resume`` skips the pairs that already have a
row without an error. The planner seed of encounter i is drawn from (seed, i), so rows repeat
exactly for the same model, seed and arms, whatever the backend, worker count or completion
order.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion.campaign.rows import Job, RowFile

__all__ = [
    "CampaignError",
    "CampaignPlan",
    "CampaignSpec",
    "plan_campaign",
    "plan_jobs",
    "run_campaign",
    "run_local",
]


class CampaignError(ValueError):
    """Bad campaign input (the CLI exits 2 with the message)."""


@dataclass(frozen=True)
class CampaignSpec:
    out_dir: Path
    arms: tuple[str, ...]
    sim: str = "kinematic"
    model_path: Path | None = None  # None with scenarios: not drawn
    count: int = 0
    seed: int = 0
    scenarios: tuple[Path, ...] = ()
    classes: tuple[str, ...] = ()  # only the drawn encounters of these classes (() = all)

    def as_json(self) -> dict:
        out = {
            "model": None if self.model_path is None else str(self.model_path),
            "count": self.count,
            "seed": self.seed,
            "arms": list(self.arms),
            "sim": self.sim,
            "scenarios": [str(p) for p in self.scenarios],
        }
        if self.classes:  # (absent: every class, as in campaigns written before the key)
            out["classes"] = sorted(self.classes)
        return out


def _model_sha256(spec: CampaignSpec) -> str | None:
    """SHA-256 of the model file's bytes (None without a model or when it cannot be read): a
    campaign directory moved to another machine or checkout resumes when the model is the
    same text, though its path differs."""
    if spec.model_path is None:
        return None
    try:
        return hashlib.sha256(Path(spec.model_path).read_bytes()).hexdigest()
    except OSError:
        return None


def run_seed(seed: int, index: int) -> int:
    """The planner seed of encounter ``index`` of ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0] & 0x7FFFFFFF)


def _scenario_files(paths: Sequence[Path]) -> list[Path]:
    files: list[Path] = []
    for p in paths:
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix in (".yaml", ".yml", ".json"))
            if not found:
                raise CampaignError(f"{p}: no scenario files (*.yaml, *.yml, *.json) in it")
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            raise CampaignError(f"{p}: no such file or directory")
    return files


def _drawn(model, seed: int, index: int) -> tuple[str, int | None, int, str, dict, str]:
    from mission.encounters import draw_encounter

    e = draw_encounter(model, seed, index)
    desc = {"model": model.name, **e.descriptors}
    return (e.id, seed, index, e.yaml(), desc, f"encounters/{e.id}.yaml")


def _scenario_encounters(spec: CampaignSpec) -> list[tuple[str, int | None, int, str, dict, str]]:
    """(id, seed, index, scenario text, descriptors, file name) of every scenario file."""
    from mission.encounters import nominal_miss_m, scenario_class
    from mission.scenario import ScenarioError, load_scenario

    out = []
    seen: set[str] = set()
    for i, f in enumerate(_scenario_files(spec.scenarios)):
        try:
            sc = load_scenario(f)
        except ScenarioError as exc:
            raise CampaignError(str(exc)) from exc
        eid = f.stem
        k = 2
        while eid in seen:
            eid, k = f"{f.stem}-{k}", k + 1
        seen.add(eid)
        miss = [m for m in nominal_miss_m(sc) if np.isfinite(m)]
        desc = {
            "model": None,
            "class": scenario_class(len(sc.traffic)),
            "intruders": len(sc.traffic),
            "legs": len(sc.mission) - 1,
            "zones": len(sc.no_fly_zones),
            "imperfect_sensing": any(
                getattr(sc.sensing, k) > 0
                for k in ("position_noise_m", "velocity_noise_m_s", "latency_s", "dropout_prob")
            ),
            "wind_m_s": float(np.hypot(sc.wind.north_m_s, sc.wind.east_m_s)),
            "nominal_miss_m": min(miss) if miss else None,
            "nominal_length_m": None,
        }
        text = f.read_text(encoding="utf-8")
        uses_file = sc.path is not None and _has_mission_file(text)
        name = str(f.resolve()) if uses_file else f"encounters/{eid}.yaml"
        out.append((eid, None, i, text, desc, name))
    return out


def _has_mission_file(text: str) -> bool:
    import yaml

    data = yaml.safe_load(text)
    return isinstance(data, dict) and data.get("mission_file") is not None


@dataclass
class CampaignPlan:
    """What is still to fly: ``jobs`` (an iterator: a model's encounters are drawn, and their
    files written, as the backend takes their jobs), ``done`` pairs already with a good row,
    ``total`` pairs in all, ``losses`` the done rows with a loss of separation, per arm."""

    jobs: Iterator[Job]
    done: int
    total: int
    losses: dict[str, int] = field(default_factory=dict)


def plan_campaign(spec: CampaignSpec, *, resume: bool = False) -> CampaignPlan:
    """Check ``resume`` against ``campaign.json``, write it, and plan the jobs. A model's
    encounter i is drawn only when its jobs are due (so a 10^5-encounter campaign starts at
    once, holds only the jobs in flight, and a resume skips finished encounters undrawn)."""
    out = spec.out_dir
    meta_path = out / "campaign.json"
    digest = None if spec.scenarios else _model_sha256(spec)  # read once, compared and kept
    if resume and meta_path.exists():
        before = json.loads(meta_path.read_text())
        now = spec.as_json()
        before.setdefault("classes", None)
        now.setdefault("classes", None)
        keys = ["model", "seed", "sim", "scenarios", "classes"]
        if digest is not None and before.get("model_sha256") is not None:
            # the model's text decides, wherever its file is now
            keys[0] = "model_sha256"
            now["model_sha256"] = digest
        for k in keys:
            if before.get(k) != now[k]:
                what = "model (its text's sha256)" if k == "model_sha256" else k
                raise CampaignError(
                    f"{meta_path}: --resume with a different {what} ({before.get(k)!r} there, "
                    f"{now[k]!r} now); use a new --out"
                )
    elif not resume and (out / "rows.jsonl").exists() and (out / "rows.jsonl").stat().st_size:
        raise CampaignError(f"{out}/rows.jsonl exists: use --resume to continue, or a new --out")
    (out / "encounters").mkdir(parents=True, exist_ok=True)
    rows = RowFile(out / "rows.jsonl")
    rows.repair()
    done: set[tuple[str, str]] = set()
    lost: set[tuple[str, str]] = set()
    for r in rows.read():
        if not r.get("error"):
            done.add((r["encounter"], r["arm"]))
            if r.get("losses_of_separation"):
                lost.add((r["encounter"], r["arm"]))
    meta = spec.as_json()
    if digest is not None:
        meta["model_sha256"] = digest
    if spec.scenarios:
        encounters = _scenario_encounters(spec)
        ids = [e[0] for e in encounters]
        source: Iterator = iter(encounters)
    else:
        from mission.encounter_model import load_model
        from mission.encounters import encounter_class, encounter_id

        model = load_model(spec.model_path)
        picked = range(spec.count)
        if spec.classes:
            picked = [i for i in picked if encounter_class(model, spec.seed, i) in spec.classes]
        drawn = [(i, encounter_id(model.name, spec.seed, i)) for i in picked]
        ids = [eid for _, eid in drawn]
        source = (
            _drawn(model, spec.seed, i)
            for i, eid in drawn
            if any((eid, a) not in done for a in spec.arms)
        )
    meta["encounters"] = len(ids)
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    n_done = sum(1 for eid in ids for a in spec.arms if (eid, a) in done)
    keep, losses = set(ids), dict.fromkeys(spec.arms, 0)
    for eid, arm in lost:  # one pass; rows of other encounters or arms are not counted
        if eid in keep and arm in losses:
            losses[arm] += 1

    def jobs() -> Iterator[Job]:
        for eid, seed, index, text, desc, name in source:
            if not name.startswith("/"):
                (out / name).write_text(text, encoding="utf-8")
            for arm in spec.arms:
                if (eid, arm) not in done:
                    yield Job(
                        eid,
                        seed,
                        index,
                        arm,
                        spec.sim,
                        run_seed(seed or 0, index),
                        text,
                        name,
                        desc,
                    )

    return CampaignPlan(jobs(), n_done, len(ids) * len(spec.arms), losses)


def plan_jobs(spec: CampaignSpec, *, resume: bool = False) -> tuple[list[Job], int]:
    """:func:`plan_campaign` with every job drawn now: (jobs still to run, pairs done)."""
    plan = plan_campaign(spec, resume=resume)
    return list(plan.jobs), plan.done


def run_local(
    jobs: Iterable[Job],
    workers: int,
    on_row: Callable[[dict], None],
    *,
    memory_limit: int | None = None,
) -> bool:
    """Run kinematic jobs on a pool of ``workers`` spawned processes, one included
    (:mod:`companion.campaign.pool`: a worker that dies costs its job an error row, each
    worker's memory is capped, BLAS runs on one thread there, so the rows are the same for any
    worker count and this process's settings are left alone); ``on_row`` for each row as it
    finishes. False if interrupted (Ctrl-C): the workers are terminated, the rows given so far
    are all there is."""
    from companion.campaign.pool import default_memory_limit, run_pool

    limit = memory_limit if memory_limit is not None else default_memory_limit(workers)
    return run_pool(jobs, workers, on_row, memory_limit=limit)


def _progress(total: int, initial: int, quiet: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="run",
        desc="campaign",
        disable=quiet,
        file=sys.stderr,
        dynamic_ncols=True,
        smoothing=0.1,
    )


def run_campaign(
    spec: CampaignSpec,
    *,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    resume: bool = False,
    quiet: bool = False,
    speedup: float = 8.0,
    memory_limit: int | None = None,
) -> tuple[bool, int]:
    """Plan and run a campaign (see the module docstring); (completed, rows written now)."""
    plan = plan_campaign(spec, resume=resume)
    jobs = plan.jobs
    bar = _progress(plan.total, plan.done, quiet)
    losses = dict(plan.losses)  # a resume's tally starts from the rows already there
    written = 0
    rows = RowFile(spec.out_dir / "rows.jsonl")

    with rows.open() as sink:

        def on_row(row: dict) -> None:
            nonlocal written
            sink.write(row)
            written += 1
            if row.get("losses_of_separation"):
                losses[row["arm"]] += 1
            bar.set_postfix_str(" ".join(f"{a}:{n}" for a, n in losses.items()) + " LoS")
            bar.update(1)

        try:
            if spec.sim == "sitl":
                from companion.campaign.sitl import run_sitl

                ok = run_sitl(jobs, spec.out_dir, workers, on_row, speedup=speedup)
            elif backend == "ray":
                from companion.campaign.ray_backend import run_ray

                ok = run_ray(jobs, on_row, num_cpus=workers, address=address)
            else:
                ok = run_local(jobs, workers, on_row, memory_limit=memory_limit)
        finally:
            bar.close()
    return ok, written


def parse_arms(text: str, allowed: Iterable[str]) -> tuple[str, ...]:
    arms = tuple(a.strip() for a in text.split(",") if a.strip())
    allowed = tuple(allowed)
    if not arms:
        raise CampaignError("--arms: give at least one arm")
    for a in arms:
        if a not in allowed:
            raise CampaignError(
                f"--arms: {a!r} is not available here (available: {', '.join(allowed)})"
            )
    if len(set(arms)) != len(arms):
        raise CampaignError("--arms: an arm is listed twice")
    return arms
