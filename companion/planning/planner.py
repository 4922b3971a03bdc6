"""The online replanner: ``Planner.step(state, tracks, now) -> PlanResult`` every t_s.

Inputs per step: the ownship :class:`companion.state.VehicleState` (NED north/east position and
velocity), intruder :class:`companion.state.Track` s (position, velocity, time of validity) and
``now`` (s, vehicle time).
Output: a :class:`PlanResult` with the path to follow (NurbsCurve pieces end to end, starting
behind the aircraft) and what the step did. Rate: every ``replan_period_s`` (0.1 s). State: the
current leg, the current curve (from the last cut point to the leg's goal), the committed piece
the aircraft is on, and a seeded ``numpy.random.Generator`` (same seed and inputs -> same paths,
as long as the deadline is not what stops the optimiser; pass a clock that does not advance for
bit-exact repeats). Time is read only from the injected ``clock`` (deadline, elapsed).

One step (the paper's deliberative loop):
  1. project the aircraft onto the current curve and move ``airspeed * t_s`` along it: the cut
     point, where the aircraft will be when this plan takes effect; passing a leg's end moves on
     to the next leg (its initial path);
  2. split the curve there (exact knot insertion). The piece behind is committed; the piece
     ahead is the base of the optimisation, its first three control points fixed (position,
     tangent and curvature continuous at the cut);
  3. intruders inside R_view are predicted (constant velocity) to the cut time;
  4. fast path: no intruder in view and no zone near the path -> keep the curve, no
     optimisation; no intruder in view and the curve still feasible -> validate only;
  5. otherwise LSHADE-COP on Delta-chi (see ``problem``), warm-started: the previously accepted
     variation is already folded into the base curve, so Delta-chi = 0 is the previous optimum
     and seeds the population with smooth lateral detours and small perturbations of it
     (:mod:`companion.planning.candidates`). A feasible previous curve gets a shorter budget
     (``improve_generations``) than an infeasible one; ``deadline_s`` is a hard stop. When
     the previous curve is infeasible, the fresh direct path (step 7) is too, and the
     previous curve's control points are clustered (a gap under 0.2 x the median), the search
     runs around the fresh path instead whenever it violates less, and on every other such
     step anyway (flag ``"fresh_base"``): its control points are evenly spread, where a curve
     shaped by many accepted variations or by the offline leg optimisation can have them
     bunched and doubling back, so that every move makes a cusp (the crowded closed loops
     then stayed infeasible for 20 s in a head-on and passed at 46-50 m). Only for clustered
     curves: always switching lost separation in a synthetic 12-intruder encounter;
  6. accept the result only if feasible (and, when the previous curve was feasible, cheaper);
     otherwise keep the previous curve and flag ``"infeasible_kept_previous"``. The previous
     curve counts as feasible up to a summed violation of ``keep_tolerance`` (0.5, i.e. a few
     decimetres): re-sampling a curve after a cut moves its samples, and a centimetre of
     "violation" found that way must not trigger a rescue;
  7. rebase: a fresh direct path from the cut point (same first three control points and
     first two interior knots, so the same C(0), C'(0), C''(0)) to the goal is evaluated on
     improvement and infeasible steps and taken when feasible and cheaper ("rebased") - the
     way back from a detour or loop once the conflict is gone. Tails with fewer than
     ``min_ctrl`` control points get knots inserted (same curve, more freedom).

The path handed to guidance ends with a straight run-out of ``runout_m`` along the last
waypoint's yaw (never optimised, not part of the mission), so that the vector field's open-end
fade happens beyond the last waypoint and the aircraft holds the requested yaw through it.

When both the previous curve and the optimiser's best are infeasible, ``best_effort`` (default
on) takes the less-violating of the two (flag ``"infeasible_best_effort"``): keeping a curve that
already violates the constraints only flies the aircraft deeper into the conflict (the paper's
rule, kept with ``best_effort=False``, lost separation in our crowded runs).

Defined results for bad input (never an exception inside the loop): a non-finite state ->
previous path, flag ``"bad_state"``; non-finite tracks are dropped (``"bad_track"``); an
intruder already closer than the VO radius -> its radius shrinks to 0.9 x the distance (only
"do not close in" is asked), flag ``"intruder_inside_safe_radius"``; a leg whose initial path
could not be made feasible (waypoints too close for the turn radius with the yaws) -> the
least-violating path is flown, flag ``"leg_infeasible"``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from companion.planning.candidates import warm_start_population
from companion.planning.initial_path import (
    LegPlan,
    Waypoint,
    direct_from_cut,
    plan_legs,
    refine,
)
from companion.planning.lshade import lshade_cop
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import (
    CurveProblem,
    Intruders,
    PlanningLimits,
    traffic_violation,
)
from companion.state import Track, VehicleState
from mission.zones import ZoneSet

__all__ = ["PlannerConfig", "PlanResult", "Planner"]


def _clustered(ctrl_m: np.ndarray, ratio: float = 0.2) -> bool:
    """Are some consecutive control points (n, 2) closer than ``ratio`` x the median gap?"""
    gaps = np.linalg.norm(np.diff(np.asarray(ctrl_m, dtype=float), axis=0), axis=1)
    return bool(gaps.size) and float(gaps.min()) < ratio * float(np.median(gaps))


@dataclass(frozen=True)
class PlannerConfig:
    limits: PlanningLimits = field(default_factory=PlanningLimits)
    replan_period_s: float = 0.1
    pop_size: int = 20
    max_generations: int = 10
    improve_generations: int = 3
    improve_every: int = 5
    deadline_s: float | None = 0.008
    max_free: int = 6
    init_sigma: float = 0.02
    detour_offsets_m: tuple[float, ...] = (60.0, 120.0, 200.0, 320.0)
    zone_near_m: float = 150.0
    offline_evals: int = 30000
    min_ctrl: int = 10  # shorter tails get knots inserted (same curve, more freedom)
    min_refine_m: float = 60.0
    runout_m: float = 300.0  # straight continuation past the last waypoint (guidance only)
    keep_tolerance: float = 0.5  # the previous curve counts as feasible up to this violation
    best_effort: bool = True  # previous curve infeasible too: take the less-violating one


@dataclass(frozen=True)
class PlanResult:
    t_s: float
    leg_index: int  # the leg the cut point is on (leg i: waypoint i -> i + 1)
    next_waypoint: int  # index of the next waypoint the aircraft has to reach
    path: tuple[NurbsCurve, ...]  # pieces end to end, from behind the aircraft onwards
    current: NurbsCurve | None  # the curve ahead of the cut point (None on the final approach)
    changed: bool  # the path geometry ahead changed in this step
    optimised: bool  # the optimiser ran
    accepted: bool  # a new solution replaced the previous curve
    feasible: bool  # the curve now ahead satisfies every constraint (as sampled)
    flags: frozenset[str]
    cost: float
    violation: float
    nfev: int
    nit: int
    intruders_in_view: int
    elapsed_s: float
    mission_complete: bool = False


class Planner:
    """Online replanner over a mission (see the module docstring)."""

    def __init__(
        self,
        waypoints: Sequence[Waypoint],
        zones: Sequence[object] | ZoneSet = (),
        config: PlannerConfig | None = None,
        *,
        seed: int = 0,
        clock: Callable[[], float] = time.perf_counter,
        legs: Sequence[LegPlan] | None = None,
    ) -> None:
        self.config = config or PlannerConfig()
        self.limits = self.config.limits
        self.waypoints = tuple(waypoints)
        self.zones = zones if isinstance(zones, ZoneSet) else ZoneSet.from_specs(zones)
        self.clock = clock
        self.rng = np.random.default_rng(seed)
        if legs is None:
            legs = plan_legs(
                self.waypoints,
                self.limits,
                self.zones,
                seed=int(self.rng.integers(2**31)),
                max_evals=self.config.offline_evals,
            )
        self.legs = list(legs)
        self.leg = 0
        self.next_waypoint = 1
        self.mission_complete = False
        last = self.legs[-1]
        d = np.array([np.cos(last.yaw_goal_rad), np.sin(last.yaw_goal_rad)])
        end = self.waypoints[-1].position_m
        run = end + np.linspace(0.0, self.config.runout_m, 4)[:, None] * d
        self._runout = NurbsCurve(run, np.ones(4), 3)
        self._leg_tables = [self._table(leg.curve) for leg in self.legs]
        self._tail: NurbsCurve | None = self.legs[0].curve
        self._head: tuple[NurbsCurve, ...] = ()
        self._tab = self._leg_tables[0]
        self._static_ok = self.legs[0].feasible  # curvature and zones hold on the current curve
        self._improve_count = 0
        self._infeasible_steps = 0  # alternates the search base on infeasible steps
        self.stats = {"steps": 0, "optimised": 0, "accepted": 0, "infeasible": 0, "bad": 0}

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _table(curve: NurbsCurve, n: int = 257):
        s = np.linspace(0.0, 1.0, n)
        return Planner._table_from(s, curve.evaluate(s)[:, :2], curve.derivative(s)[:, :2])

    @staticmethod
    def _table_from(s: np.ndarray, pts: np.ndarray, tang: np.ndarray):
        """(s (m,), points (m, 2), arc (m,), tangents (m, 2)): the current curve sampled."""
        arc = np.concatenate([[0.0], np.cumsum(np.sqrt((np.diff(pts, axis=0) ** 2).sum(1)))])
        return (s, pts, arc, tang)

    def _cut_table(self, s_cut: float, tail: NurbsCurve) -> None:
        """The tail's table from the current one: same geometry, s' = (s - s_cut)/(1 - s_cut)."""
        s, pts, _, tang = self._tab
        keep = s > s_cut + 1e-12
        s_new = np.concatenate([[0.0], (s[keep] - s_cut) / (1.0 - s_cut)])
        cp = tail.control_points[:, :2]
        self._tab = self._table_from(
            s_new, np.vstack([cp[:1], pts[keep]]), np.vstack([cp[1:2] - cp[:1], tang[keep]])
        )

    def _accept(self, problem: CurveProblem, x: np.ndarray, statically_ok: bool) -> None:
        self._tail = problem.curve(x)
        P, w = problem.decode(x[None, :])
        pts, d1, _ = problem.basis.evaluate(P, w, check=False)
        self._tab = self._table_from(problem.s, pts[0], d1[0])
        self._static_ok = statically_ok

    def _traffic_ok(self, intr: Intruders) -> tuple[bool, float]:
        """Validate the current curve against traffic only, on its table (no new problem)."""
        if len(intr) == 0:
            return True, 0.0
        lim = self.limits
        s, pts, arc, tang = self._tab
        if lim.use_vo:
            marks = np.arange(0.0, 1.2 * lim.airspeed_m_s * lim.horizon_s, lim.vo_spacing_m)
            idx = np.unique(np.minimum(np.searchsorted(arc, marks), arc.size - 1))
        else:
            idx = np.arange(arc.size)
        v = traffic_violation(pts[None, idx], tang[None, idx], arc[None, idx], intr, lim)
        viol = float(np.maximum(v, 0.0).sum())
        return viol == 0.0, viol

    def _project(self, pos: np.ndarray, window_m: float = 250.0) -> float:
        """Arc length (m) along the current curve of the point closest to ``pos``, searched
        only over its first ``window_m``: the aircraft is near the last cut point, and a
        global search would jump ahead wherever the path comes back near itself (a loop).
        Negative (the along-track distance) when the aircraft is behind the curve's start."""
        s, pts, arc, _ = self._tab
        n = max(2, int(np.searchsorted(arc, window_m)) + 1)
        pts, arc = pts[:n], arc[:n]
        a, b = pts[:-1], pts[1:]
        ab = b - a
        f = np.clip(((pos - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0.0, 1.0)
        d2 = ((a + f[:, None] * ab - pos) ** 2).sum(1)
        k = int(np.argmin(d2))
        if k == 0 and f[0] <= 0.0:
            # behind the curve's start (late after a slow first replan, or lagging in a wide
            # turn): negative, so the cut waits for the aircraft instead of running ahead of
            # it at airspeed (it once ran 600 m ahead and declared the final approach while
            # the aircraft was still a leg away)
            return float(min(0.0, ((pos - a[0]) * ab[0]).sum() / max(np.linalg.norm(ab[0]), 1e-9)))
        return float(arc[k] + f[k] * (arc[k + 1] - arc[k]))

    def _param_at(self, arc_m: float) -> float:
        s, _, arc, _ = self._tab
        return float(np.interp(arc_m, arc, s))

    def _path(self) -> tuple[NurbsCurve, ...]:
        pieces = list(self._head)
        if self._tail is not None:
            pieces.append(self._tail)
        if self.leg + 1 < len(self.legs):
            pieces.append(self.legs[self.leg + 1].curve)
        if self.leg + 2 >= len(self.legs) and self.config.runout_m > 0:
            pieces.append(self._runout)
        return tuple(pieces)

    def _result(self, now: float, t0: float, flags: set[str], **kw) -> PlanResult:
        base = dict(
            changed=False,
            optimised=False,
            accepted=False,
            feasible=True,
            cost=float("nan"),
            violation=0.0,
            nfev=0,
            nit=0,
            intruders_in_view=0,
        )
        base.update(kw)
        if "leg_advanced" in flags:
            base["changed"] = True
        if self.legs[self.leg].flags:
            flags |= set(self.legs[self.leg].flags)
        return PlanResult(
            t_s=float(now),
            leg_index=self.leg,
            next_waypoint=self.next_waypoint,
            path=self._path(),
            current=self._tail,
            flags=frozenset(flags),
            elapsed_s=float(self.clock() - t0),
            mission_complete=self.mission_complete,
            **base,
        )

    def _update_reached(self, pos: np.ndarray, flags: set[str]) -> None:
        while self.next_waypoint < len(self.waypoints):
            wp = self.waypoints[self.next_waypoint]
            leg = self.legs[self.next_waypoint - 1]
            d = pos - wp.position_m
            along = float(np.dot(d, [np.cos(leg.yaw_goal_rad), np.sin(leg.yaw_goal_rad)]))
            near = np.hypot(d[0], d[1]) <= wp.acceptance_radius_m
            passed = self.leg >= self.next_waypoint and along >= 0.0
            if not (near or passed):
                return
            self.next_waypoint += 1
            flags.add("waypoint_reached")
            if self.next_waypoint >= len(self.waypoints):
                self.mission_complete = True
                flags.add("mission_complete")

    def _intruders(self, pos: np.ndarray, tracks: Sequence[Track], now: float, flags: set[str]):
        lim = self.limits
        t_cut = now + self.config.replan_period_s
        rows = []
        for tr in tracks:
            p0, v = tr.position_ned_m[:2], tr.velocity_ned_m_s[:2]
            if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(v)) and np.isfinite(tr.t_s)):
                flags.add("bad_track")
                continue
            p_now = p0 + (now - tr.t_s) * v
            if np.hypot(*(p_now - pos)) > lim.view_range_m:
                continue
            t_ref = t_cut if lim.use_vo else now  # VO off: obstacles at their current position
            p = p0 + (t_ref - tr.t_s) * v
            rows.append((p, v, float(np.hypot(*(p_now - pos)))))
        if not rows:
            return Intruders.empty()
        P = np.array([r[0] for r in rows])
        V = np.array([r[1] for r in rows], dtype=float)
        dist = np.array([r[2] for r in rows])
        R = np.full(len(rows), lim.vo_radius_m)
        inside = dist < lim.vo_radius_m
        if inside.any():
            flags.add("intruder_inside_safe_radius")
            R = np.where(inside, 0.9 * dist, R)
        return Intruders(P, V, R)

    def _initial_population(self, problem: CurveProblem) -> np.ndarray:
        cfg = self.config
        return warm_start_population(
            problem,
            pop_size=cfg.pop_size,
            detour_offsets_m=cfg.detour_offsets_m,
            init_sigma=cfg.init_sigma,
            rng=self.rng,
        )

    def optimise(self, problem: CurveProblem, feasible0: bool, t0: float):
        """One replan's LSHADE-COP run on ``problem`` (budget per the config, deadline counted
        from ``t0`` on the injected clock). Returns the LshadeResult."""
        cfg = self.config
        gens = cfg.improve_generations if feasible0 else cfg.max_generations
        init = self._initial_population(problem)
        remaining = None
        if cfg.deadline_s is not None:
            remaining = max(cfg.deadline_s - (self.clock() - t0), 0.0)
        return lshade_cop(
            problem.evaluate,
            problem.bounds,
            max_evals=init.shape[0] * (gens + 1),
            seed=int(self.rng.integers(2**31)),
            x0=problem.x0,
            init_population=init,
            deadline_s=remaining,
            clock=self.clock,
            pop_init_factor=init.shape[0] / problem.dim,
            pop_min=min(4, init.shape[0]),
        )

    def _fresh_problem(self, intr: Intruders) -> CurveProblem | None:
        """The direct path from the cut point to the leg's goal as a problem (Delta-chi = 0 is
        that path), or None when the current curve is too short to rebuild."""
        goal = self.waypoints[self.leg + 1].position_m
        yaw = self.legs[self.leg].yaw_goal_rad
        curve = direct_from_cut(self._tail, goal, yaw, self.limits.min_turn_radius_m)
        if curve is None:
            return None
        return CurveProblem(
            curve,
            self.limits,
            goal_pose=(goal, yaw),
            zones=self.zones,
            intruders=intr,
            max_free=self.config.max_free,
        )

    def initial_population(self, problem: CurveProblem) -> np.ndarray:
        """The warm-start population a replan would use (public for benchmarks)."""
        return self._initial_population(problem)

    def problem_at_start(self, tracks: Sequence[Track], now: float = 0.0) -> CurveProblem:
        """The problem the first replan would solve with the aircraft at waypoint 0 (for
        benchmarks; does not change the planner's state)."""
        lim = self.limits
        tab = self._leg_tables[0]
        s_cut = float(np.interp(lim.airspeed_m_s * self.config.replan_period_s, tab[2], tab[0]))
        tail = self.legs[0].curve.split(s_cut)[1]
        intr = self._intruders(self.waypoints[0].position_m, tracks, now, set())
        return CurveProblem(
            tail,
            lim,
            goal_pose=(self.waypoints[1].position_m, self.legs[0].yaw_goal_rad),
            zones=self.zones,
            intruders=intr,
            max_free=self.config.max_free,
        )

    # ------------------------------------------------------------------ the step
    def step(self, state: VehicleState, tracks: Sequence[Track], now: float) -> PlanResult:
        """One replanning step (module docstring). Never raises for bad numbers in the loop."""
        t0 = self.clock()
        flags: set[str] = set()
        self.stats["steps"] += 1
        if self.mission_complete:
            return self._result(now, t0, flags | {"mission_complete"})
        vals = (state.north_m, state.east_m, state.vn_m_s, state.ve_m_s, now)
        if not np.all(np.isfinite(vals)):
            self.stats["bad"] += 1
            return self._result(now, t0, flags | {"bad_state"})
        pos = np.array([state.north_m, state.east_m], dtype=float)
        self._update_reached(pos, flags)
        if self.mission_complete or self._tail is None:
            return self._result(now, t0, flags)
        lim = self.limits
        cfg = self.config
        # 1. the cut point: aircraft projected, then airspeed * t_s along the curve
        arc_cut = self._project(pos) + lim.airspeed_m_s * cfg.replan_period_s
        head: list[NurbsCurve] = []
        while arc_cut >= self._tab[2][-1] - 1e-6:
            arc_cut -= self._tab[2][-1]
            head.append(self._tail)
            if self.leg + 1 >= len(self.legs):
                self._tail = None
                self._head = tuple(head)
                flags.add("final_approach")
                return self._result(now, t0, flags, changed=True)
            self.leg += 1
            self._tail = self.legs[self.leg].curve
            self._tab = self._leg_tables[self.leg]
            self._static_ok = self.legs[self.leg].feasible
            flags.add("leg_advanced")
        if arc_cut > 1e-3:
            s_cut = self._param_at(arc_cut)
            if 0.0 < s_cut < 1.0:
                piece, self._tail = self._tail.split(s_cut)
                head.append(piece)
                self._cut_table(s_cut, self._tail)
        if head:
            self._head = tuple(head)
        # 3. traffic and zones
        intr = self._intruders(pos, tracks, now, flags)
        tail_pts = self._tab[1]
        zone_near = self.zones.near(
            tail_pts, lim.safe_radius_m + lim.zone_margin_m + cfg.zone_near_m
        )
        zone_near = zone_near or not self._static_ok  # a curve needing repair is never skipped
        if len(intr) == 0 and not zone_near:
            flags.add("fast_path")
            return self._result(now, t0, flags)
        self._improve_count += 1
        if self._static_ok:
            # zones and curvature were checked when this curve was accepted; only traffic moves
            ok, viol = self._traffic_ok(intr)
            if ok and (len(intr) == 0 or self._improve_count % cfg.improve_every):
                flags.add("validated")
                return self._result(now, t0, flags, intruders_in_view=len(intr))
        goal = self.waypoints[self.leg + 1].position_m
        if self._tail.n_ctrl < cfg.min_ctrl and self._tab[2][-1] > cfg.min_refine_m:
            self._tail = refine(self._tail, cfg.min_ctrl)  # same geometry: the table holds
        problem = CurveProblem(
            self._tail,
            lim,
            goal_pose=(goal, self.legs[self.leg].yaw_goal_rad),
            zones=self.zones,
            intruders=intr,
            max_free=cfg.max_free,
        )
        f0, g0 = problem.evaluate(problem.x0[None, :])
        viol0 = float(np.maximum(g0[0], 0.0).sum())
        feasible0 = viol0 <= cfg.keep_tolerance
        common = dict(intruders_in_view=len(intr), cost=float(f0[0]), violation=viol0)
        if feasible0 and (len(intr) == 0 or self._improve_count % cfg.improve_every):
            flags.add("validated")
            return self._result(now, t0, flags, **common)
        # a fresh direct path from the cut point (same start, so continuity holds) is the way
        # out of a detour or loop that is no longer needed: take it when feasible and shorter
        fresh = self._fresh_problem(intr)
        if fresh is not None:
            ff, gf = fresh.evaluate(fresh.x0[None, :])
            if np.all(gf[0] <= 0.0) and (not feasible0 or ff[0] < f0[0] - 1e-6):
                self._accept(fresh, fresh.x0, True)
                self.stats["accepted"] += 1
                flags.add("rebased")
                return self._result(
                    now,
                    t0,
                    flags,
                    changed=True,
                    accepted=True,
                    intruders_in_view=len(intr),
                    cost=float(ff[0]),
                )
            # both infeasible and the current curve's control points bunched together (many
            # accepted variations, or the offline leg optimisation, can leave them clustered
            # and doubling back, where any move makes a cusp and the optimiser cannot turn
            # away from the conflict): search around the fresh direct path, whose control
            # points are evenly spread, whenever it violates less and on every other such
            # step anyway
            if (
                not feasible0
                and fresh.dim
                and _clustered(problem.P0)
                and (
                    float(np.maximum(gf[0], 0.0).sum()) <= viol0 or self._infeasible_steps % 2 == 1
                )
            ):
                problem = fresh
                f0 = ff
                flags.add("fresh_base")
        if problem.dim == 0:
            flags.add("no_freedom")
            if not feasible0:
                flags.add("infeasible_kept_previous")
            return self._result(now, t0, flags, feasible=feasible0, **common)
        # 5. optimise within the budget and deadline
        res = self.optimise(problem, feasible0, t0)
        self.stats["optimised"] += 1
        better = res.feasible and (not feasible0 or res.fun < f0[0] - 1e-9)
        if better:
            self._accept(problem, res.x, True)
            self.stats["accepted"] += 1
            return self._result(
                now,
                t0,
                flags,
                changed=True,
                optimised=True,
                accepted=True,
                intruders_in_view=len(intr),
                cost=float(res.fun),
                violation=0.0,
                nfev=res.nfev,
                nit=res.nit,
            )
        if not feasible0:
            self._infeasible_steps += 1
        if not feasible0 and cfg.best_effort and res.violation < viol0:
            _, g_best = problem.evaluate(res.x[None, :])
            self._accept(problem, res.x, bool(g_best[0, 0] <= 0 and g_best[0, 1] <= 0))
            self.stats["infeasible"] += 1
            flags.add("infeasible_best_effort")
            return self._result(
                now,
                t0,
                flags,
                changed=True,
                optimised=True,
                accepted=True,
                feasible=False,
                intruders_in_view=len(intr),
                cost=float(res.fun),
                violation=float(res.violation),
                nfev=res.nfev,
                nit=res.nit,
            )
        if not feasible0:
            self.stats["infeasible"] += 1
            flags.add("infeasible_kept_previous")
        return self._result(
            now, t0, flags, optimised=True, feasible=feasible0, nfev=res.nfev, nit=res.nit, **common
        )
