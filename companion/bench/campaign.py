"""``swerve bench campaign``: encounters per minute per core, per arm, in the kinematic loop.

Input: a list of scenarios (``mission.scenario_types.Scenario``; :func:`measure` takes any list)
and the arms. Two samples are flown by default:

- the **model sample** (:func:`model_sample`): the first :data:`MODEL_COUNT` encounters of
  seed :data:`MODEL_SEED` of a campaign's encounter model (the shipped default model unless
  ``--model`` names another), drawn and flown exactly as ``swerve campaign run`` flies them
  (the scenario file's text parsed back, the planner seed ``run_seed(seed, index)``). These
  are the encounters the issue's speed target is about ("10,000 encounters of the ``swerve``
  arm"), so the result's ``target`` is judged on this sample;
- the **fixed sample** (:func:`default_sample`): the built-in scenarios, the
  ``companion.sim.scenarios`` synthetic encounters as scenarios, and :data:`RANDOM_COUNT`
  seeded random collision-course encounters (:func:`random_encounter`: 1-4 intruders meeting
  the nominal fly-by path where the aircraft will be, any approach angle, 15-45 m/s, one or two
  legs with a turn up to 100 deg, no zones). Harder and longer than the model's typical
  encounter (``crowded-20``, long built-ins); kept so that figures stay comparable with the
  bench's history.

``--scenarios FILE...`` flies the given files instead of both samples.
Output: one JSON-able dict; ``describe`` renders it. Progress goes to stderr.

Measured per arm, one process, one core, each encounter flown by every arm in turn (the first
arm pays the mission's offline path search, the others find it remembered, as in a campaign
worker that flies one encounter's arms together): CPU seconds per encounter
(``time.process_time``: less sensitive than wall time to other processes on a shared machine,
though not immune; wall seconds beside it), encounters per
minute per core (60 / mean CPU seconds), simulated seconds per CPU second, replan wall latency
p50/p99 over all replans (measured beside the frozen clock), and the projection
``hours_10000_on_2_cores`` (10,000 encounters of the sample's mix on two such cores). The
planner's clock is frozen, as in campaigns (runs repeat; the optimiser stops on its evaluation
budget), so the figures are the cost of a campaign run, not of a live flight. Outcomes (losses
of separation, the smallest separations, incursions, missions completed) are reported beside
the speed, so that a speed-up that changes decisions shows in the same output.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from collections.abc import Sequence

import numpy as np

HELP = "kinematic campaign speed: encounters per minute per core per arm (and their outcomes)"

RANDOM_COUNT = 20
RANDOM_SEED = 12
QUICK_DURATION_S = 20.0
#: the model sample: this many encounters of this seed (no campaign in the README uses it)
MODEL_COUNT = 60
MODEL_SEED = 100


def _scenario(name, waypoints, traffic, zones=(), duration_s=200.0, altitude_m=120.0):
    from mission.frames import GeoOrigin
    from mission.scenario_types import (
        SCENARIO_VERSION,
        AircraftSpec,
        Scenario,
        ScenarioWaypoint,
        SensingSpec,
        WindSpec,
    )

    return Scenario(
        version=SCENARIO_VERSION,
        name=name,
        origin=GeoOrigin(-19.87, -43.96, 850.0),
        aircraft=AircraftSpec("J3Cub", 23.0, 100.0, 50.0),
        altitude_m=altitude_m,
        mission=tuple(
            ScenarioWaypoint(float(n), float(e), None if yaw is None else float(np.degrees(yaw)))
            for n, e, yaw in waypoints
        ),
        no_fly_zones=tuple(zones),
        traffic=tuple(traffic),
        sensing=SensingSpec(),
        wind=WindSpec(),
        duration_s=float(duration_s),
    )


def _cv(icao: int, start_ne, vel_ne, altitude_m: float):
    from mission.scenario_types import TrafficSpec

    return TrafficSpec(
        icao=int(icao),
        callsign=f"T{icao & 0xFFFF:04X}",
        appear_s=0.0,
        start_ned_m=(float(start_ne[0]), float(start_ne[1]), -float(altitude_m)),
        velocity_ned_m_s=(float(vel_ne[0]), float(vel_ne[1]), 0.0),
    )


def synthetic_scenarios() -> list:
    """``companion.sim.scenarios`` encounters as scenarios (the same geometry, at 120 m)."""
    from companion.sim.scenarios import NAMES, encounter
    from mission.zones import ZoneSet

    out = []
    for name in NAMES:
        e = encounter(name)
        traffic = [
            _cv(i.icao, (i.north_m, i.east_m), (i.vn_m_s, i.ve_m_s), 120.0) for i in e.intruders
        ]
        wps = [(w.north_m, w.east_m, w.yaw_rad) for w in e.waypoints]
        zones = ZoneSet.from_specs(e.zones).zones
        out.append(_scenario(name, wps, traffic, zones, e.duration_s))
    return out


def random_encounter(rng: np.random.Generator, name: str):
    """One random collision-course encounter (module docstring); pure in ``rng``."""
    from mission.nominal import fillet_path

    v = 23.0
    length1 = float(rng.uniform(1500.0, 3000.0))
    wps = [(0.0, 0.0, 0.0), (length1, 0.0, None)]
    if rng.random() < 0.5:
        turn = float(np.radians(rng.uniform(-100.0, 100.0)))
        length2 = float(rng.uniform(800.0, 2000.0))
        wps.append((length1 + length2 * math.cos(turn), length2 * math.sin(turn), None))
    nominal = fillet_path(np.array([w[:2] for w in wps]), 100.0, step_m=1.0)
    seg = np.hypot(*np.diff(nominal, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    traffic = []
    for k in range(int(rng.integers(1, 5))):
        s = float(rng.uniform(0.15, 0.9)) * arc[-1]
        meet = nominal[int(np.searchsorted(arc, s))]
        t_meet = s / v
        miss = float(rng.uniform(-40.0, 40.0))  # unmitigated miss distance under R_safe
        course = float(rng.uniform(-math.pi, math.pi))
        speed = float(rng.uniform(15.0, 45.0))
        vel = speed * np.array([math.cos(course), math.sin(course)])
        side = np.array([-math.sin(course), math.cos(course)])
        start = meet + miss * side - vel * t_meet
        traffic.append(_cv(0xB00000 + k, start, vel, 120.0))
    return _scenario(name, wps, traffic, (), arc[-1] / v + 60.0)


def default_sample(random_count: int = RANDOM_COUNT) -> list:
    """The fixed sample (module docstring), in order: built-ins, synthetic, random."""
    from mission.scenario import builtin_names, load_builtin

    rng = np.random.default_rng(RANDOM_SEED)
    out = [load_builtin(n) for n in builtin_names()]
    out += synthetic_scenarios()
    out += [random_encounter(rng, f"random-{i:02d}") for i in range(random_count)]
    return out


def model_sample(
    model_path: str | None = None, count: int = MODEL_COUNT, seed: int = MODEL_SEED
) -> tuple[str, list, list[int]]:
    """Encounters 0..count-1 of ``seed`` of the model at ``model_path`` (default: the shipped
    default model) as a campaign flies them: the model's name, the scenarios parsed from the
    encounter files' text, and the planner seed of each (``run_seed(seed, index)``)."""
    from companion.campaign.runner import _drawn, run_seed
    from mission.encounter_model import default_model_path, load_model
    from mission.scenario import parse_scenario_text

    model = load_model(model_path or default_model_path())
    scenarios, seeds = [], []
    for i in range(count):
        _, _, _, text, _, name = _drawn(model, seed, i)  # the campaign's own draw and file
        scenarios.append(parse_scenario_text(text, name, None))
        seeds.append(run_seed(seed, i))
    return model.name, scenarios, seeds


def measure(
    scenarios: Sequence[object],
    arms: Sequence[str] = ("swerve", "no-vo", "unmitigated", "ap-avoidance"),
    *,
    seed: int = 0,
    seeds: Sequence[int] | None = None,
    progress: bool = True,
    **kw,
) -> dict:
    """Fly every scenario with every arm (``kw`` go to ``run_scenario``, e.g. ``dt_s`` or
    ``duration_s``); per-arm speed and outcome figures and the per-encounter rows. The planner
    seed is ``seeds[k]`` for scenario k when ``seeds`` is given, else ``seed`` for all."""
    from companion.sim.kinematic import run_scenario

    if seeds is not None and len(seeds) != len(scenarios):
        raise ValueError(f"{len(seeds)} seeds for {len(scenarios)} scenarios")
    rows_by_arm: dict[str, list] = {arm: [] for arm in arms}
    latencies: dict[str, list] = {arm: [] for arm in arms}
    for k, sc in enumerate(scenarios):  # each encounter with every arm, as a campaign worker
        for arm in arms:
            c0, w0 = time.process_time(), time.perf_counter()
            r = run_scenario(sc, arm=arm, seed=seed if seeds is None else seeds[k], **kw)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            s = r.summary
            latencies[arm].append(np.asarray(r.replan_ms, dtype=float))
            rows_by_arm[arm].append(
                {
                    "scenario": sc.name,
                    "cpu_s": cpu,
                    "wall_s": wall,
                    "sim_s": s["sim_seconds"],
                    "los": s["losses_of_separation"],
                    "min_sep_m": s["min_separation_m"],
                    "incursions": s["nfz_incursions"],
                    "complete": s["mission_complete"],
                    "max_deviation_m": r.max_deviation_m,
                }
            )
            if progress:
                print(
                    f"  {arm:13s} {sc.name:22s} cpu {cpu:6.2f} s  sim {s['sim_seconds']:6.1f} s"
                    f"  LoS {s['losses_of_separation']}",
                    file=sys.stderr,
                )
    out = {}
    for arm in arms:
        rows = rows_by_arm[arm]
        lat = np.concatenate(latencies[arm]) if rows else np.zeros(0)
        cpu = [r["cpu_s"] for r in rows]
        sim = sum(r["sim_s"] for r in rows)
        per_min = 60.0 * len(rows) / sum(cpu) if sum(cpu) > 0 else math.inf
        seps = [r["min_sep_m"] for r in rows if r["min_sep_m"] is not None]
        out[arm] = {
            "encounters": len(rows),
            "cpu_s_mean": statistics.fmean(cpu),
            "cpu_s_median": statistics.median(cpu),
            "cpu_s_max": max(cpu),
            "wall_s_total": sum(r["wall_s"] for r in rows),
            "sim_s_mean": sim / len(rows),
            "encounters_per_min_per_core": per_min,
            "sim_s_per_cpu_s": sim / sum(cpu) if sum(cpu) > 0 else math.inf,
            "hours_10000_on_2_cores": 10000.0 / (2.0 * per_min) / 60.0,
            "replan_ms_p50": float(np.percentile(lat, 50)) if lat.size else None,
            "replan_ms_p99": float(np.percentile(lat, 99)) if lat.size else None,
            "encounters_with_los": sum(r["los"] > 0 for r in rows),
            "min_separation_m": min(seps) if seps else None,
            "incursions": sum(r["incursions"] for r in rows),
            "completed": sum(bool(r["complete"]) for r in rows),
            "rows": rows,
        }
    return out


def run(
    quick: bool = False, scenarios: Sequence[object] | None = None, model: str | None = None
) -> dict:
    """The bench (module docstring): the model sample (``model``: a model file, default the
    shipped one) and the fixed sample, or ``scenarios`` alone; quick: two model encounters and
    one fixed one, 20 s each (plumbing only)."""
    kw = {"duration_s": QUICK_DURATION_S} if quick else {}
    t0 = time.perf_counter()
    out: dict = {
        "bench": "campaign",
        "quick": quick,
        "dt_s": 0.02,
        "clock": "frozen (evaluation budget bounds the optimiser)",
        "model": None,
        "fixed_sample": None,
    }
    if scenarios is not None:
        scenarios = list(scenarios)[:2] if quick else list(scenarios)
        print(f"swerve bench campaign: {len(scenarios)} encounters x 4 arms", file=sys.stderr)
        out["sample"] = [sc.name for sc in scenarios]
        out["arms"] = measure(scenarios, **kw)
    else:
        count = 2 if quick else MODEL_COUNT
        name, drawn, seeds = model_sample(model, count, MODEL_SEED)
        print(
            f"swerve bench campaign: model sample, {count} encounters of seed {MODEL_SEED}"
            " x 4 arms",
            file=sys.stderr,
        )
        out["model"] = {
            "path": str(model) if model else "default",
            "name": name,
            "seed": MODEL_SEED,
            "count": count,
        }
        out["sample"] = [sc.name for sc in drawn]
        out["arms"] = measure(drawn, seeds=seeds, **kw)
        fixed = default_sample(0 if quick else RANDOM_COUNT)
        fixed = fixed[:1] if quick else fixed
        print(
            f"swerve bench campaign: fixed sample, {len(fixed)} encounters x 4 arms",
            file=sys.stderr,
        )
        out["fixed_sample"] = {"sample": [sc.name for sc in fixed], "arms": measure(fixed, **kw)}
    out["wall_s"] = time.perf_counter() - t0
    out["target"] = {
        "swerve_encounters_per_min_per_core": 10000 / 120 / 2,
        "judged_on": "given scenarios" if scenarios is not None else "model sample",
    }
    return out


def _table(title: str, arms: dict) -> list[str]:
    lines = [
        title,
        f"{'arm':14s} {'enc/min/core':>12s} {'cpu s med':>9s} {'cpu s max':>9s}"
        f" {'sim s/cpu s':>11s} {'10k on 2 cores':>14s} {'LoS':>4s} {'min sep':>8s}",
    ]
    for arm, a in arms.items():
        sep = "-" if a["min_separation_m"] is None else f"{a['min_separation_m']:.1f}"
        lines.append(
            f"{arm:14s} {a['encounters_per_min_per_core']:12.1f} {a['cpu_s_median']:9.2f}"
            f" {a['cpu_s_max']:9.2f} {a['sim_s_per_cpu_s']:11.1f}"
            f" {a['hours_10000_on_2_cores']:12.2f} h {a['encounters_with_los']:4d} {sep:>8s}"
        )
    return lines


def describe(result: dict) -> str:
    head = f"(kinematic, dt {result['dt_s']} s, frozen planner clock)"
    m = result.get("model")
    if m:
        title = (
            f"swerve bench campaign: model sample, encounters 0-{m['count'] - 1} of seed"
            f" {m['seed']} of the {m['name']} model {head}"
        )
    else:
        title = f"swerve bench campaign: {len(result['sample'])} encounters per arm {head}"
    lines = _table(title, result["arms"])
    fixed = result.get("fixed_sample")
    if fixed:
        lines += [""] + _table(
            f"fixed sample: {len(fixed['sample'])} encounters (built-ins, synthetic, random)",
            fixed["arms"],
        )
    t = result["target"]
    lines.append(
        f"target: swerve >= {t['swerve_encounters_per_min_per_core']:.1f} encounters/min/core"
        f" (10,000 in 2 h on 2 cores), judged on the {t['judged_on']}"
    )
    return "\n".join(lines)
