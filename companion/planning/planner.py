"""The online replanner: ``Planner.step(state, tracks, now) -> PlanResult`` every t_s.

Inputs per step: the ownship :class:`companion.state.VehicleState` (NED north/east position and
velocity), intruder :class:`companion.state.Track` s valid at ``now`` (as the tracker gives
them) and ``now`` (s, vehicle time). Output: a :class:`PlanResult` with the path to follow
(NurbsCurve pieces end to end, starting behind the aircraft) and what the step did. Rate: every
``replan_period_s`` (0.1 s). State: the mission progress and current curve
(:class:`~companion.planning.progress.MissionProgress`), two step counters and a seeded
``numpy.random.Generator`` (same seed and inputs -> same paths, as long as the deadline is not
what stops the optimiser; pass a clock that does not advance for bit-exact repeats). Time is
read only from the injected ``clock`` (deadline, elapsed).

One step (the paper's deliberative loop), each part in its own module:

1. progress: waypoints reached; an aircraft more than a turn radius from the point it
   projects onto gets a fresh direct curve from where it is ("rejoined", see
   :meth:`~companion.planning.progress.MissionProgress.rejoin`); the cut point
   ``airspeed * t_s`` beyond the aircraft's projection on the current curve, where the
   aircraft will be when this plan takes effect; the curve is split there (exact knot
   insertion): the piece behind is committed, the piece ahead is the base of the
   optimisation with its first three control points fixed (position, tangent and curvature
   continuous at the cut);
2. traffic: the intruders in view, predicted to the cut time;
2a. a waypoint reached (``advance_reached``, on by default): when the waypoint the current
   curve still flies through already counts as reached (within its acceptance radius),
   there is a leg after it, and the current curve conflicts with the traffic, the rest of
   the way to it is dropped: the current curve becomes a fresh direct one from the aircraft
   to the next waypoint ("advanced_reached", by
   :meth:`~companion.planning.progress.MissionProgress.rejoin`). Otherwise the last ~50 m
   to the point itself, on its yaw, are a curve too short to change ("no_freedom") for
   about two seconds, taken at the moment an intruder crossing there is closest;
2b. span (``span``, on by default): when the current curve is a leg's last airspeed x
   horizon_s or less, there is a next leg, the current curve passes the traffic check and
   the two as one curve (:meth:`~companion.planning.progress.MissionProgress.span`) do not,
   the current curve becomes that one -- to the next leg's goal, through the waypoint on its
   yaw, whose control point and the two either side of it stay fixed in every search
   (``_free_idx``), the fresh path and the bands' curve built to the waypoint and continued
   by the next leg ("spanned"). Otherwise a conflict just past a waypoint is on the next
   leg, which no search of the current one can change, and the searches near the waypoint
   have only the last few hundred metres before it to work with. (A conflict before the
   waypoint too is left to the leg's own problem: through the waypoint on its yaw, with the
   points about it fixed, the spanned problem has less freedom there than the next leg's
   from its cut, and spanning such steps lost separation that the leg's problem kept.);
3. fast path: no intruder in view and no zone near a curve known to hold -> keep it; a curve
   whose zones and curvature were checked when accepted is re-checked against traffic only;
4. acceptance (:func:`~companion.planning.acceptance.decide`): validate the previous curve,
   rebase onto the fresh direct path from the cut point (same C(0), C'(0), C''(0)), or run
   LSHADE-COP on Delta-chi (see ``problem``) around the previous curve or the fresh path, and
   then accept, fly the best effort or keep the previous curve. The search is warm-started:
   the previously accepted variation is folded into the base curve, so Delta-chi = 0 is the
   previous optimum, and the population adds smooth lateral detours and small perturbations
   (:mod:`companion.planning.candidates`). A feasible previous curve gets a shorter budget
   (``improve_generations``, every ``improve_every``-th step with traffic in view; while the
   fresh direct path is clear and not shorter only every ``clear_improve_every``-th of those,
   acceptance rule 2b: such searches gained a median 0.8 m) than an infeasible one;
   ``deadline_s`` is a hard stop. Tails with fewer than ``min_ctrl`` control points get knots
   inserted first (same curve, more freedom).
5. rescue (``bands``, on by default; VO on only: the bands predict the intruders' motion,
   which the plain replanner of VO off does not): a step that still ends infeasible with
   traffic in view (the search stayed infeasible, or the base had no freedom) asks the bands
   (:mod:`companion.planning.bands`) for a way out: the curve that turns onto the
   conflict-free track nearest the current course (clear of the zones too, ``band_zones``),
   holds it and turns back for the goal. It is
   flown as it is when it satisfies every constraint ("band_resolution"); otherwise, when it
   violates less than the best so far, LSHADE-COP runs around it too, and its result is taken
   when feasible or a best effort violating less than the first search's ("band_base"). The
   search around the previous or fresh curve always runs first, so the rescue never changes
   a step that search solves (as a replacement for that search it ended steps infeasible the
   search alone would have solved). Measured on the default campaign model: see the README.
6. separation first (``separation_first``, on by default; VO on only): the VO constraint
   asks for more than separation -- its radius has a margin, and it extrapolates each
   sample's velocity in a straight line -- so the summed violation that ranks infeasible
   curves is a proxy: a best effort can violate less and still fly closer. When a step ends
   infeasible and the curve it would fly, flown at airspeed against the intruders at
   constant velocity, comes within the safe radius inside the bands' look-ahead, the
   candidate that keeps the most separation (the previous curve, the bands' curve) is flown
   instead when it keeps more ("separation_first"), of those that break the zone constraint
   g1 nowhere along them. ``zones_ahead_only`` (off by default) asks only that they keep
   every zone's hard clearance over the same look-ahead (from a start already closer: not
   close in), leaving a far end that crosses a zone -- the fresh curve on to the next goal
   after a waypoint, a bands' curve turning back for the goal -- to the replans that
   follow. Measured on the campaign's zone encounters (README, "Where it stands
   (2026-12-25, late)"): fewer losses of separation, but one zone incursion in 2,537
   (the aircraft 31 m outside best-effort curves that turned tighter than kappa_max while
   riding the zone's 25 m hard clearance) and a built-in flight that passes a waypoint off
   its yaw, so it is not the default.

The path handed to guidance ends with a straight run-out of ``runout_m`` along the last
waypoint's yaw (never optimised, not part of the mission), so that the vector field's open-end
fade happens beyond the last waypoint and the aircraft holds the requested yaw through it.

Defined results for bad input (never an exception inside the loop): a non-finite state ->
previous path, flag ``"bad_state"``; non-finite tracks are dropped (``"bad_track"``); an
intruder already closer than the VO radius -> ``"intruder_inside_safe_radius"`` (see
``traffic``); a leg whose initial path could not be made feasible (waypoints too close for the
turn radius with the yaws) -> the least-violating path is flown, flag ``"leg_infeasible"``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from companion.planning.acceptance import (
    Action,
    Candidate,
    Optimised,
    Rules,
    decide,
    previous_holds,
)
from companion.planning.bands import band_curve, resolution
from companion.planning.candidates import warm_start_population
from companion.planning.initial_path import LegPlan, Waypoint, direct_from_cut, offline_legs
from companion.planning.lshade import LshadeResult, lshade_cop
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import CurveProblem, Intruders, PlanningLimits
from companion.planning.progress import CurveTable, MissionProgress, join_index
from companion.planning.traffic import (
    intruders_at_cut,
    predicted_separation,
    traffic_ok,
    zones_kept_ahead,
)
from companion.state import Track, VehicleState
from mission.zones import ZoneSet

__all__ = ["PlannerConfig", "PlanResult", "Planner"]


def clustered(ctrl_m: np.ndarray, ratio: float = 0.2) -> bool:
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
    bands: bool = True  # rescue of steps still infeasible: the direction bands (step 5)
    band_lookahead_s: float = 30.0
    clear_improve_every: int = 4  # improvement steps while the direct path is clear: every
    # n-th searches (acceptance rule 2b on the others; 1: all, as before)
    span: bool = True  # near a waypoint with a conflict past it, plan through it (step 2b)
    band_zones: bool = True  # the bands' tracks keep clear of the zones too (step 5)
    advance_reached: bool = True  # a waypoint reached, the curve through it conflicting:
    # plan for the next one from the aircraft (step 2a)
    separation_first: bool = True  # a step still infeasible whose curve would lose
    # separation flies the candidate that keeps the most (step 6)
    zones_ahead_only: bool = False  # step 6's candidates need keep the zones over the
    # look-ahead their separation is judged over, not along the whole curve (measured, off)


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
            legs = offline_legs(
                self.waypoints,
                self.limits,
                self.zones,
                seed=int(self.rng.integers(2**31)),
                max_evals=self.config.offline_evals,
            )
        self.legs = list(legs)
        runout = None
        if self.config.runout_m > 0:
            yaw = self.legs[-1].yaw_goal_rad
            along = np.linspace(0.0, self.config.runout_m, 4)[:, None]
            run = self.waypoints[-1].position_m + along * np.array([np.cos(yaw), np.sin(yaw)])
            runout = NurbsCurve(run, np.ones(4), 3)
        self.progress = MissionProgress(self.waypoints, self.legs, runout)
        self._improve_count = 0  # steps that were not a fast path: every improve_every-th
        self._due_count = 0  # improvement steps due: every clear_improve_every-th searches a
        # clear direct route too
        self._infeasible_steps = 0  # alternates the search base on infeasible steps

    def problem(self, curve: NurbsCurve, intruders: Intruders) -> CurveProblem:
        """The optimisation problem around ``curve`` (from the cut point to the leg's goal).
        A spanned curve (:meth:`MissionProgress.span`) keeps the waypoint it passes through
        and the two control points either side of it fixed (so it is flown through on its
        yaw, straight there); of ``max_free`` free points half come before it, the rest
        after."""
        return CurveProblem(
            curve,
            self.limits,
            free_idx=self._free_idx(curve),
            goal_pose=self.progress.goal_pose,
            zones=self.zones,
            intruders=intruders,
            max_free=self.config.max_free,
        )

    def _free_idx(self, curve: NurbsCurve) -> np.ndarray | None:
        """The free control points of a spanned curve (:meth:`problem`); None otherwise (the
        first ``max_free`` after the three the cut fixes)."""
        j = join_index(curve) if self.progress.via is not None else None
        if j is None:
            return None
        n, k = curve.n_ctrl, self.config.max_free
        before = list(range(3, min(j - 2, n - 3)))
        after = list(range(max(j + 3, 3), n - 3))
        take = min(len(before), max((k + 1) // 2, k - len(after)))
        return np.array(sorted(before[:take] + after[: k - take]), dtype=int)

    def initial_population(self, problem: CurveProblem) -> np.ndarray:
        """The warm-start population of a search around ``problem``'s Delta-chi = 0."""
        cfg = self.config
        return warm_start_population(
            problem,
            pop_size=cfg.pop_size,
            detour_offsets_m=cfg.detour_offsets_m,
            init_sigma=cfg.init_sigma,
            rng=self.rng,
        )

    def optimise(self, problem: CurveProblem, feasible0: bool, t0: float) -> LshadeResult:
        """One replan's LSHADE-COP run on ``problem`` (budget per the config, deadline counted
        from ``t0`` on the injected clock)."""
        cfg = self.config
        gens = cfg.improve_generations if feasible0 else cfg.max_generations
        init = self.initial_population(problem)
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

    def _accept(self, problem: CurveProblem, x: np.ndarray, static_ok: bool) -> None:
        P, w = problem.decode(x[None, :])
        pts, d1, _ = problem.basis.evaluate(P, w, check=False)
        table = CurveTable.from_samples(problem.s, pts[0], d1[0])
        self.progress.accept(problem.curve(x), table, static_ok)

    def _result(self, now: float, t0: float, flags: set[str], **kw) -> PlanResult:
        prog = self.progress
        fields = dict(changed=False, optimised=False, accepted=False, feasible=True)
        fields.update(cost=float("nan"), violation=0.0, nfev=0, nit=0, intruders_in_view=0)
        fields.update(kw)
        fields["changed"] = fields["changed"] or "leg_advanced" in flags
        return PlanResult(
            t_s=float(now),
            leg_index=prog.leg,
            next_waypoint=prog.next_waypoint,
            path=prog.path(),
            current=prog.tail,
            flags=frozenset(flags | set(self.legs[prog.leg].flags)),
            elapsed_s=float(self.clock() - t0),
            mission_complete=prog.mission_complete,
            **fields,
        )

    def _band(self, tail: NurbsCurve, intr: Intruders, problems: dict) -> Candidate | None:
        """The direction-bands curve from the cut (:mod:`companion.planning.bands`) as a
        candidate (its problem stored as ``problems["band"]``), or None."""
        cp = np.asarray(tail.control_points, dtype=float)[:, :2]
        tan = cp[1] - cp[0]
        psi0 = float(np.arctan2(tan[1], tan[0]))
        lim = self.limits
        zones = self.zones if self.config.band_zones else None
        track, hold, _ = resolution(cp[0], psi0, intr, lim, self.config.band_lookahead_s,
                                    zones, lim.zone_hard_clearance_m)  # fmt: skip
        prog = self.progress
        goal, yaw = prog.goal_pose if prog.via is None else prog.via_pose
        curve = band_curve(tail, track, hold, goal, yaw, self.limits, intr)
        if prog.via is not None:
            curve = prog.through_via(curve)
        if curve is None:
            return None
        problems["band"] = self.problem(curve, intr)
        return self._candidate(problems["band"])

    def _rescue(self, tail, intr, problems, previous, fresh, rules, d, res, t0):
        """A step that ends infeasible (``d``, after the search ``res`` or with no freedom):
        the direction-bands curve (:mod:`companion.planning.bands`). Returns ``(d, res, band)``:
        ``band`` (a Candidate) when the bands' curve is feasible as it is (fly it); else the
        decision and result of a search around it when that does better than ``d`` -- a
        feasible curve, or a best effort violating less than the first search's -- with base
        ``"band"``; else ``d`` and ``res`` unchanged. The search around the previous (or
        fresh) curve always runs first, so a step it solves is never changed."""
        band = self._band(tail, intr, problems)
        if band is None:
            return d, res, None
        if band.feasible:
            return d, res, band
        best = previous.violation if res is None else min(previous.violation, res.violation)
        if not band.dim or band.violation >= best:
            return d, res, None
        found = self.optimise(problems["band"], False, t0)
        d2 = decide(previous, fresh, Optimised(found.fun, found.violation, found.feasible), rules)
        if d2.action is Action.ACCEPT or (
            d2.action is Action.BEST_EFFORT and found.violation < best
        ):
            return replace(d2, base="band", flags=d2.flags | {"band_base"}), found, None
        return d, res, None

    def _separation_first(self, d, res, problems: dict, intr: Intruders) -> str | None:
        """Step 6: the curve a step that ends infeasible would fly (the best effort, or the
        previous curve kept), if flown at airspeed against the intruders at constant
        velocity, comes closer than the safe radius within the bands' look-ahead: of the
        other candidates that keep g1 (the previous curve, the bands' curve), the name
        of the one that keeps the most separation when that is more; else None."""
        lim, ahead = self.limits, self.config.band_lookahead_s
        v, r_safe = lim.airspeed_m_s, lim.safe_radius_m
        if d.action is Action.BEST_EFFORT:
            chosen = CurveTable.of_curve(problems[d.base].curve(res.x))
        else:
            chosen = self.progress.table
        sep = predicted_separation(chosen, intr, v, ahead)
        if sep >= r_safe:
            return None
        options = []
        if d.action is Action.BEST_EFFORT:
            options.append(("previous", problems["previous"], self.progress.table))
        if "band" in problems:
            band = problems["band"]
            options.append(("band", band, CurveTable.of_curve(band.base)))
        best, most = None, sep
        for name, problem, table in options:
            _, g = problem.evaluate(problem.x0[None, :])
            if g[0, 1] > 0.0 and not (  # a zone: never traded for separation
                self.config.zones_ahead_only
                and zones_kept_ahead(table, self.zones, lim.zone_hard_clearance_m, v, ahead)
            ):
                continue
            kept = predicted_separation(table, intr, v, ahead)
            if kept > most:
                best, most = name, kept
        return best

    @staticmethod
    def _candidate(problem: CurveProblem, with_clusters: bool = False) -> Candidate:
        f, g = problem.evaluate(problem.x0[None, :])
        viol = float(np.maximum(g[0], 0.0).sum())
        return Candidate(float(f[0]), viol, problem.dim, with_clusters and clustered(problem.P0))

    def step(self, state: VehicleState, tracks: Sequence[Track], now: float) -> PlanResult:
        """One replanning step (module docstring). Never raises for bad numbers in the loop."""
        t0, flags, prog, lim, cfg = self.clock(), set(), self.progress, self.limits, self.config
        if prog.mission_complete:
            return self._result(now, t0, flags | {"mission_complete"})
        if not np.all(np.isfinite((state.north_m, state.east_m, state.vn_m_s, state.ve_m_s, now))):
            return self._result(now, t0, flags | {"bad_state"})
        pos = np.array([state.north_m, state.east_m], dtype=float)
        prog.update_reached(pos, flags)
        if prog.mission_complete or prog.tail is None:
            return self._result(now, t0, flags)
        if (
            prog.off_path_m(pos) > lim.min_turn_radius_m
            and np.hypot(state.vn_m_s, state.ve_m_s) > 1.0
        ):
            course = float(np.arctan2(state.ve_m_s, state.vn_m_s))
            prog.rejoin(pos, course, lim.min_turn_radius_m, flags)
        prog.cut(pos, lim.airspeed_m_s * cfg.replan_period_s, flags)
        if prog.tail is None:
            return self._result(now, t0, flags, changed=True)
        intr = intruders_at_cut(tracks, pos, now, now + cfg.replan_period_s, lim, flags)
        if (
            cfg.advance_reached
            and len(intr)
            and prog.through_reached()
            and np.hypot(state.vn_m_s, state.ve_m_s) > 1.0
            and not traffic_ok(prog.table, intr, lim)[0]
        ):  # the waypoint counts already: go on for the next one from here
            course = float(np.arctan2(state.ve_m_s, state.vn_m_s))
            prog.rejoin(pos, course, lim.min_turn_radius_m, flags)
            flags.add("advanced_reached")
            prog.cut(pos, lim.airspeed_m_s * cfg.replan_period_s, flags)
            if prog.tail is None:
                return self._result(now, t0, flags, changed=True)
        if (
            cfg.span
            and len(intr)
            and prog.can_span(lim.airspeed_m_s * lim.horizon_s)
            and traffic_ok(prog.table, intr, lim)[0]
        ):  # clear up to the waypoint: is the conflict past it?
            curve, table = prog.spanned(cfg.min_ctrl)
            if not traffic_ok(table, intr, lim)[0]:
                prog.span(curve, table, flags)
        seen = dict(intruders_in_view=len(intr))
        near_m = lim.zone_clearance_m + cfg.zone_near_m
        if len(intr) == 0 and prog.static_ok and not self.zones.near(prog.table.points_m, near_m):
            return self._result(now, t0, flags | {"fast_path"})
        self._improve_count += 1
        due = len(intr) > 0 and self._improve_count % cfg.improve_every == 0
        self._due_count += due
        rules = Rules(
            cfg.keep_tolerance,
            cfg.best_effort,
            due,
            self._infeasible_steps % 2 == 1,
            due and self._due_count % max(1, cfg.clear_improve_every) == 0,
        )
        if prog.static_ok and not due and traffic_ok(prog.table, intr, lim)[0]:
            return self._result(now, t0, flags | {"validated"}, **seen)
        prog.refine(cfg.min_ctrl, cfg.min_refine_m)
        problems = {"previous": self.problem(prog.tail, intr)}
        previous = self._candidate(problems["previous"], with_clusters=True)
        kept = dict(cost=previous.cost, violation=previous.violation, **seen)
        if previous_holds(previous, rules):
            return self._result(now, t0, flags | {"validated"}, **kept)
        goal, yaw = prog.goal_pose if prog.via is None else prog.via_pose
        fresh_curve = direct_from_cut(prog.tail, goal, yaw, lim.min_turn_radius_m)
        if prog.via is not None:
            fresh_curve = prog.through_via(fresh_curve)
        fresh = None
        if fresh_curve is not None:
            problems["fresh"] = self.problem(fresh_curve, intr)
            fresh = self._candidate(problems["fresh"])
        d = decide(previous, fresh, None, rules)
        if d.action is Action.VALIDATED:
            return self._result(now, t0, flags | d.flags | {"validated"}, **kept)
        res = None
        if d.action is Action.SEARCH:
            res = self.optimise(problems[d.base], d.previous_feasible, t0)
            d = decide(previous, fresh, Optimised(res.fun, res.violation, res.feasible), rules)
            self._infeasible_steps += not d.previous_feasible and d.action is not Action.ACCEPT
        stuck = not d.previous_feasible and d.action not in (Action.ACCEPT, Action.REBASE)
        spent = (0, 0) if res is None else (res.nfev, res.nit)
        if stuck and cfg.bands and lim.use_vo and len(intr):
            d, res, band = self._rescue(
                prog.tail, intr, problems, previous, fresh, rules, d, res, t0
            )
            if res is not None and d.base == "band":
                spent = (spent[0] + res.nfev, spent[1] + res.nit)
            if band is not None:  # the bands' way out, as it is
                self._accept(problems["band"], problems["band"].x0, True)
                taken = dict(changed=True, accepted=True, cost=band.cost, **seen)
                taken.update(optimised=res is not None, nfev=spent[0], nit=spent[1])
                return self._result(now, t0, flags | {"band_resolution"}, **taken)
        ran = {} if res is None else dict(optimised=True, nfev=spent[0], nit=spent[1])
        pick = None
        still = stuck and d.action not in (Action.ACCEPT, Action.REBASE)  # after the rescue
        if still and cfg.separation_first and lim.use_vo and len(intr):
            pick = self._separation_first(d, res, problems, intr)
        if pick == "band":  # the bands' way out keeps more separation than the rest
            band = problems["band"]
            f, g = band.evaluate(band.x0[None, :])
            self._accept(band, band.x0, bool(g[0, 0] <= 0 and g[0, 1] <= 0))
            viol = float(np.maximum(g[0], 0.0).sum())
            taken = dict(changed=True, accepted=True, feasible=False, **seen, **ran)
            return self._result(
                now, t0, flags | {"separation_first"}, cost=float(f[0]), violation=viol, **taken
            )
        if pick == "previous":
            kept_flags = (d.flags - {"infeasible_best_effort"}) | {"infeasible_kept_previous"}
            d = replace(d, action=Action.KEEP, flags=kept_flags | {"separation_first"})
        flags |= d.flags
        taken = dict(changed=True, accepted=True, **seen, **ran)
        if d.action is Action.REBASE:
            self._accept(problems["fresh"], problems["fresh"].x0, True)
            return self._result(now, t0, flags, cost=fresh.cost, **taken)
        if d.action is Action.ACCEPT:
            self._accept(problems[d.base], res.x, True)
            return self._result(now, t0, flags, cost=float(res.fun), **taken)
        if d.action is Action.BEST_EFFORT:
            _, g = problems[d.base].evaluate(res.x[None, :])
            self._accept(problems[d.base], res.x, bool(g[0, 0] <= 0 and g[0, 1] <= 0))
            worst = dict(cost=float(res.fun), violation=float(res.violation), feasible=False)
            return self._result(now, t0, flags, **taken, **worst)
        return self._result(now, t0, flags, feasible=d.previous_feasible, **kept, **ran)
