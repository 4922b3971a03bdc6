"""``swerve bench planner``: the online replanner, timed, scored and compared with scipy.

Input: ``quick`` (a tiny workload that only checks the plumbing). Output: one JSON-able dict;
``describe`` renders it for people. Progress goes to stderr. Everything runs in one process,
one core (the planner is single-threaded; BLAS is limited to one thread while measuring, as a
10 Hz planner on a shared 2-core companion should be).

Two parts, all in one run:

1. Situations, two kinds. (a) Synthetic (fixed, ``situations()``): ownship at (0, 0) heading
   north on a 2500 m leg to (2500, 0) (yaw 0), the first replan's problem (cut 2.3 m ahead).
   Geometries ``head-on``, ``crossing`` (from the right), ``overtaking`` (a slower aircraft
   ahead) and ``crowded``, with 0, 1, 10 or 20 intruders (the geometry's intruder meets the path
   23 s ahead, the others cross it 23-70 s ahead, every other one on a collision course) and 0
   or 5 no-fly zones beside the path. Many of these are already feasible at Delta-chi = 0
   (VO^tau only sees about 25 s ahead). (b) Recorded: the problems the planner actually had to
   solve in the VO-on closed loops below (every ``synthetic-*`` encounter run with VO on),
   the first ``RECORDED_PER_RUN`` replans whose current curve had become infeasible (at least
   2 s apart): the moments a conflict is detected. Per situation:
   - online: the replanner's optimisation exactly as ``Planner.step`` runs it (population 20,
     10 generations from an infeasible start, 3 from a feasible one, 8 ms deadline), repeated
     from the same cut point (each replan warm-started from the previous best, as the planner
     keeps its least-violating curve) until feasible, at most ``ONLINE_REPLANS`` = 10 times
     (1 s of replanning at 10 Hz); t_online is the summed optimisation time;
   - offline: LSHADE-COP on the same problem with 20,000 evaluations (population 100);
   - scipy: ``scipy.optimize.differential_evolution`` on the same problem (vectorised, the
     constraints as one NonlinearConstraint, the same warm-start rows plus Gaussian samples
     around Delta-chi = 0 as its initial population, polish off), stopped as soon as its best
     is feasible and at most as long as the online path, or after ``SCIPY_CAP_S``.
   ``feasible_rate`` = online feasible / offline feasible (situations with a known feasible
   answer); ``feasible_rate_first_replan`` the same after the first replan alone.
   ``length_overhead`` = mean over situations both solved of (L_online - L_offline) /
   L_offline, L the path length of the remaining leg. ``speedup_vs_scipy`` = median over
   situations the online run solved of t_scipy / t_online (a censored t_scipy = the cap counts
   as reached at the cap: a lower bound).
2. Kinematic closed loops (``companion.sim.scenarios``; run first, they also record (b)):
   ``synthetic-head-on``, ``-crossing``, ``-overtaking`` and ``-crowded-12`` (12 intruders,
   2 zones), each with VO on and off, and ``synthetic-crowded-20`` (20 intruders, 5 zones) with
   VO on; planner clock = perf_counter (the deadline is live). ``replan_ms_p50`` and
   ``replan_ms_p99`` are over every replan of the synthetic-crowded-20 run (the 20 intruders /
   5 zones acceptance case); per-run figures and safety outcomes, scored by
   ``mission.scoring`` as every flight is, are reported beside them.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

HELP = "online replanner: replan times, feasibility, length overhead, speed-up vs scipy DE"

SCIPY_CAP_S = 2.0
ONLINE_REPLANS = 10
RECORDED_PER_RUN = 4
OFFLINE_EVALS = 20000


@dataclass(frozen=True)
class Situation:
    name: str
    geometry: str
    n_intruders: int
    n_zones: int


def situations(quick: bool = False) -> list[Situation]:
    """The fixed synthetic set (see module docstring)."""
    out = [Situation(f"empty-z{z}", "none", 0, z) for z in (0, 5)]
    for geo in ("head-on", "crossing", "overtaking", "crowded"):
        for n in (1, 10, 20):
            if geo == "crowded" and n == 1:
                continue
            for z in (0, 5):
                out.append(Situation(f"{geo}-{n}-z{z}", geo, n, z))
    if quick:
        return [out[0], out[2], out[-1]]
    return out


ZONES5 = (
    ("circle", 600.0, 330.0, 150.0),
    ("circle", 1300.0, -380.0, 200.0),
    ("polygon", [(1800, 150), (2100, 150), (2100, 400), (1800, 400)]),
    ("circle", 400.0, -420.0, 120.0),
    ("polygon", [(900, 600), (1200, 600), (1200, 800), (900, 800)]),
)


def _tracks(sit: Situation):
    import numpy as np

    from companion.sim.scenarios import collision_intruder
    from companion.state import Track

    v = 23.0
    # the geometry's intruder meets the nominal path 23 s ahead (just inside what VO^tau checks)
    meet = (530.0, 0.0)
    first = {
        "head-on": collision_intruder(1, meet, 530.0 / v, np.pi, 25.0),
        "crossing": collision_intruder(1, meet, 530.0 / v, -np.pi / 2, 25.0),
        "overtaking": collision_intruder(1, meet, 530.0 / v, 0.0, 5.0),
        "crowded": collision_intruder(1, meet, 530.0 / v, 2.3, 30.0),
    }
    intr = [first[sit.geometry]] if sit.n_intruders else []
    rng = np.random.default_rng(1000 + sit.n_intruders)
    for i in range(1, sit.n_intruders):
        # further traffic from the front half, crossing the nominal path 23-70 s ahead: every
        # other one a designed conflict, the rest passing 150-500 m to either side
        t = float(rng.uniform(23.0, 70.0))
        miss = 0.0 if i % 2 == 0 else float(rng.choice([-1.0, 1.0]) * rng.uniform(150.0, 500.0))
        intr.append(
            collision_intruder(
                100 + i,
                (v * t, miss),
                t,
                float(np.pi + rng.uniform(-np.pi / 2, np.pi / 2)),
                float(rng.uniform(15.0, 35.0)),
            )
        )
    return [Track.level(x.icao, 0.0, x.north_m, x.east_m, x.vn_m_s, x.ve_m_s) for x in intr]


def _problem(sit: Situation):
    from companion.planning.initial_path import Waypoint
    from companion.planning.planner import Planner, PlannerConfig

    zones = ZONES5[: sit.n_zones]
    wps = [Waypoint(0.0, 0.0, 0.0), Waypoint(2500.0, 0.0, 0.0)]
    planner = Planner(wps, zones, PlannerConfig(), seed=7, clock=time.perf_counter)
    return planner, problem_at_start(planner, _tracks(sit))


def problem_at_start(planner, tracks, now: float = 0.0):
    """The problem the planner's first replan would solve with the aircraft at waypoint 0
    (its state is not changed): the first leg cut airspeed * t_s ahead, the intruders at the
    cut time."""
    from companion.planning.progress import CurveTable
    from companion.planning.traffic import intruders_at_cut

    lim, t_s = planner.limits, planner.config.replan_period_s
    leg = planner.legs[0].curve
    s_cut = CurveTable.of_curve(leg).param_at(lim.airspeed_m_s * t_s)
    pos = planner.waypoints[0].position_m
    intr = intruders_at_cut(tracks, pos, now, now + t_s, lim, set())
    return planner.problem(leg.split(s_cut)[1], intr)


def problem_length(problem, curve) -> float:
    """Path length (m) of a curve on the problem's geometry samples (the cost's length)."""
    import numpy as np

    pts = curve.evaluate(problem.s_geo)
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


def _scipy_time(problem, init, target_len_m: float, seed: int) -> tuple[float, bool]:
    import numpy as np
    from scipy.optimize import NonlinearConstraint, differential_evolution

    cache: dict = {}

    def both(x):  # x (D, S); evaluate once for objective and constraints
        x = np.asarray(x, dtype=float).reshape(problem.dim, -1)
        if x.shape[1] == 0:
            return np.zeros(0), np.zeros((0, 3))
        key = (x.shape, x.tobytes())
        if cache.get("key") != key:
            f, g = problem.evaluate(x.T)
            cache.update(key=key, f=f, g=g)
        return cache["f"], cache["g"]

    reached = {"t": None}
    t0 = time.perf_counter()

    def callback(intermediate_result):
        x = intermediate_result.x
        _, g = problem.evaluate(x[None, :])
        if np.all(g <= 0.0) and problem_length(problem, problem.curve(x)) <= target_len_m:
            reached["t"] = time.perf_counter() - t0
            return True
        return time.perf_counter() - t0 > SCIPY_CAP_S

    rng = np.random.default_rng(seed)
    width = problem.bounds[:, 1] - problem.bounds[:, 0]
    size = max(15 * problem.dim, init.shape[0] + 5)
    extra = problem.x0 + 0.1 * width * rng.standard_normal((size - init.shape[0], problem.dim))
    pop = np.clip(np.vstack([init, extra]), problem.bounds[:, 0], problem.bounds[:, 1])
    differential_evolution(
        lambda x: both(x)[0],
        problem.bounds,
        constraints=[NonlinearConstraint(lambda x: both(x)[1].T, -np.inf, 0.0)],
        vectorized=True,
        init=pop,
        maxiter=100000,
        tol=0.0,
        atol=0.0,
        polish=False,
        seed=seed,
        callback=callback,
    )
    t = reached["t"]
    return (SCIPY_CAP_S if t is None else t), t is not None


def _static(quick: bool, recorded: list) -> dict:
    import numpy as np

    from companion.planning.lshade import lshade_cop
    from companion.planning.problem import CurveProblem

    cases = []
    for sit in situations(quick):
        planner, problem = _problem(sit)
        cases.append((sit.name, sit.n_intruders, sit.n_zones, planner, problem))
    cases += recorded
    rows = []
    for k, (name, n_intr, n_zones, planner, problem) in enumerate(cases):
        print(f"  situation {name} ...", file=sys.stderr)
        f0, g0 = problem.evaluate(problem.x0[None, :])
        feasible0 = bool(np.all(g0 <= 0))
        init = planner.initial_population(problem)
        # online: up to ONLINE_REPLANS replans (1 s at 10 Hz) from the same cut point, each
        # warm-started from the previous one's best, stopping at the first feasible answer
        t_online = 0.0
        replans = 0
        cur = problem
        res = None
        first_ok = None
        for _ in range(ONLINE_REPLANS):
            f_c, g_c = cur.evaluate(cur.x0[None, :])
            feas_c = bool(np.all(g_c <= 0))
            t0 = time.perf_counter()
            res = planner.optimise(cur, feas_c, t0)
            t_online += time.perf_counter() - t0
            replans += 1
            ok = res.feasible or feas_c
            first_ok = ok if first_ok is None else first_ok
            if ok:
                break
            cur = CurveProblem(
                cur.curve(res.x),
                cur.limits,
                goal_pose=cur.goal_pose,
                zones=cur.zones,
                intruders=cur.intruders,
                max_free=planner.config.max_free,
            )
        online_ok = bool(res.feasible or feas_c)
        if res.feasible:
            online_curve = cur.curve(res.x)
        else:
            online_curve = cur.curve(cur.x0)
        online_len = problem_length(problem, online_curve)
        off = lshade_cop(
            problem.evaluate,
            problem.bounds,
            max_evals=300 if quick else OFFLINE_EVALS,
            seed=k,
            x0=problem.x0,
            init_population=init,
            init_sigma=0.05,
            pop_init_factor=100.0 / problem.dim,
        )
        row = {
            "situation": name,
            "intruders": n_intr,
            "zones": n_zones,
            "dim": problem.dim,
            "online_ms": 1e3 * t_online,
            "online_replans": replans,
            "online_feasible": bool(online_ok),
            "first_replan_feasible": bool(first_ok),
            "offline_feasible": bool(off.feasible or feasible0),
            "online_length_m": online_len if online_ok else None,
            "offline_length_m": None,
            "scipy_s": None,
            "scipy_reached": None,
        }
        if off.feasible or feasible0:
            x_off = off.x if off.feasible else problem.x0
            row["offline_length_m"] = problem.report(x_off)["length_m"]
        if online_ok and not quick:
            # scipy must reach, on the original problem, a feasible path at least as short
            t_sc, ok = _scipy_time(problem, init, online_len, seed=k)
            row["scipy_s"], row["scipy_reached"] = t_sc, ok
        rows.append(row)
    solvable = [r for r in rows if r["offline_feasible"]]
    both = [r for r in solvable if r["online_feasible"]]
    over = [(r["online_length_m"] - r["offline_length_m"]) / r["offline_length_m"] for r in both]
    speed = [r["scipy_s"] / (r["online_ms"] / 1e3) for r in both if r["scipy_s"] is not None]
    first = [r for r in solvable if r["first_replan_feasible"]]
    return {
        "situations": rows,
        "feasible_rate": len(both) / len(solvable) if solvable else None,
        "feasible_rate_first_replan": len(first) / len(solvable) if solvable else None,
        "length_overhead": float(np.mean(over)) if over else None,
        "length_overhead_max": float(np.max(over)) if over else None,
        "speedup_vs_scipy": float(np.median(speed)) if speed else None,
        "speedup_vs_scipy_min": float(np.min(speed)) if speed else None,
        "scipy_censored": sum(1 for r in both if r["scipy_reached"] is False),
    }


def _recording_planner(e, k_max: int):
    """A Planner that keeps the first ``k_max`` problems it had to solve from an infeasible
    curve (at least 2 s of sim time apart): the moments a conflict is first detected."""
    from companion.planning.planner import Planner, PlannerConfig

    class Recorder(Planner):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            self.recorded, self.last, self.steps = [], -1000, 0

        def step(self, state, tracks, now):
            self.steps += 1
            return super().step(state, tracks, now)

        def optimise(self, problem, feasible0, t0):
            step = self.steps
            if not feasible0 and len(self.recorded) < k_max and step - self.last >= 20:
                self.recorded.append((step, problem))
                self.last = step
            return super().optimise(problem, feasible0, t0)

    return Recorder(e.waypoints, e.zones, PlannerConfig(), seed=0, clock=time.perf_counter)


def _closed_loop(quick: bool) -> tuple[dict, list, list]:
    import numpy as np

    from companion.sim.kinematic import run_closed_loop
    from companion.sim.scenarios import encounter

    recorded = []

    runs = {}
    all_ms = []
    cases = [("synthetic-head-on", True)] if quick else []
    if not quick:
        for name in (
            "synthetic-head-on",
            "synthetic-crossing",
            "synthetic-overtaking",
            "synthetic-crowded-12",
        ):
            cases += [(name, True), (name, False)]
        cases.append(("synthetic-crowded-20", True))
    for name, vo in cases:
        print(f"  closed loop {name} vo={'on' if vo else 'off'} ...", file=sys.stderr)
        e = encounter(name)
        dur = 20.0 if quick else e.duration_s
        planner = _recording_planner(e, 1 if quick else RECORDED_PER_RUN) if vo else None
        r = run_closed_loop(
            e.waypoints,
            e.intruders,
            e.zones,
            duration_s=dur,
            use_vo=vo,
            clock=time.perf_counter,
            planner=planner,
        )
        if planner is not None:
            for step, problem in planner.recorded:
                recorded.append(
                    (
                        f"{name}@{step / 10:.1f}s",
                        len(problem.intruders),
                        len(e.zones),
                        planner,
                        problem,
                    )
                )
        ms = r.replan_ms
        all_ms.append(ms)
        runs[f"{name}/vo-{'on' if vo else 'off'}"] = {
            "intruders": len(e.intruders),
            "zones": len(e.zones),
            "replans": r.replans,
            "optimised": r.optimised,
            "infeasible_replans": r.infeasible_replans,
            "replan_ms_p50": float(np.percentile(ms, 50)),
            "replan_ms_p99": float(np.percentile(ms, 99)),
            "replan_ms_max": float(ms.max()),
            "min_separation_m": r.min_separation_m,
            "losses_of_separation": r.losses_of_separation,
            "nfz_incursions": r.nfz_incursions,
            "waypoints_reached": int(sum(r.waypoint_reached)),
            "waypoints_total": len(r.waypoint_reached),
            "max_yaw_error_deg": float(max(r.waypoint_yaw_error_deg)),
            "max_flown_curvature_per_m": r.max_flown_curvature_per_m,
            "mission_complete": r.mission_complete,
            "flown_length_m": r.flown_length_m,
        }
    return runs, all_ms, recorded


def run(quick: bool) -> dict:
    import numpy as np

    from companion.process import configure_planner_process

    configure_planner_process()
    t0 = time.perf_counter()
    print("swerve bench planner: closed loops", file=sys.stderr)
    loops, all_ms, recorded = _closed_loop(quick)
    print("swerve bench planner: situations", file=sys.stderr)
    static = _static(quick, recorded)
    key = "synthetic-crowded-20/vo-on"
    key = key if key in loops else next(iter(loops))
    pooled = np.concatenate(all_ms)
    return {
        "replan_ms_p50": loops[key]["replan_ms_p50"],
        "replan_ms_p99": loops[key]["replan_ms_p99"],
        "replan_ms_case": key,
        "replan_ms_p50_all_runs": float(np.percentile(pooled, 50)),
        "replan_ms_p99_all_runs": float(np.percentile(pooled, 99)),
        "feasible_rate": static["feasible_rate"],
        "feasible_rate_first_replan": static["feasible_rate_first_replan"],
        "length_overhead": static["length_overhead"],
        "length_overhead_max": static["length_overhead_max"],
        "speedup_vs_scipy": static["speedup_vs_scipy"],
        "speedup_vs_scipy_min": static["speedup_vs_scipy_min"],
        "scipy_cap_s": SCIPY_CAP_S,
        "scipy_censored": static["scipy_censored"],
        "offline_evals": OFFLINE_EVALS,
        "situations": static["situations"],
        "closed_loop": loops,
        "quick": quick,
        "wall_s": time.perf_counter() - t0,
    }


def describe(result: dict) -> str:
    def fmt(v, spec=".3g"):
        return "-" if v is None else format(v, spec)

    lines = [
        f"replan ms p50 / p99 ({result['replan_ms_case']}): "
        f"{fmt(result['replan_ms_p50'], '.2f')} / {fmt(result['replan_ms_p99'], '.2f')}"
        f"   (all runs: {fmt(result['replan_ms_p50_all_runs'], '.2f')} / "
        f"{fmt(result['replan_ms_p99_all_runs'], '.2f')})",
        f"feasible_rate {fmt(result['feasible_rate'])}   length_overhead "
        f"{fmt(result['length_overhead'])} (max {fmt(result['length_overhead_max'])})   "
        f"speedup_vs_scipy {fmt(result['speedup_vs_scipy'])} (min "
        f"{fmt(result['speedup_vs_scipy_min'])}, censored {result['scipy_censored']})",
        "",
        f"{'situation':22s} {'D':>3s} {'online ms':>9s} {'on':>3s} {'off':>3s} "
        f"{'L online':>9s} {'L offline':>9s} {'scipy s':>8s}",
    ]
    for r in result["situations"]:
        on = "y" if r["online_feasible"] else "n"
        off = "y" if r["offline_feasible"] else "n"
        lines.append(
            f"{r['situation']:22s} {r['dim']:3d} {r['online_ms']:9.2f} {on:>3s} {off:>3s} "
            f"{fmt(r['online_length_m'], '9.1f'):>9s} {fmt(r['offline_length_m'], '9.1f'):>9s} "
            f"{fmt(r['scipy_s'], '8.3f'):>8s}"
        )
    lines += [
        "",
        f"{'closed loop':22s} {'p50':>6s} {'p99':>6s} {'min sep':>8s} {'LoS':>4s} {'NFZ':>4s} "
        f"{'wps':>5s} {'yaw°':>5s} {'done':>5s} {'infeas':>7s}",
    ]
    for name, r in result["closed_loop"].items():
        sep = r["min_separation_m"]
        lines.append(
            f"{name:22s} {r['replan_ms_p50']:6.2f} {r['replan_ms_p99']:6.2f} "
            f"{fmt(sep, '8.1f'):>8s} {r['losses_of_separation']:4d} {r['nfz_incursions']:4d} "
            f"{r['waypoints_reached']}/{r['waypoints_total']:<3d} {r['max_yaw_error_deg']:5.1f} "
            f"{'yes' if r['mission_complete'] else 'no':>5s} "
            f"{r['infeasible_replans']:3d}/{r['replans']}"
        )
    lines.append(f"wall {result['wall_s']:.0f} s")
    return "\n".join(lines)
