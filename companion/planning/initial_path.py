"""Initial path per mission leg: a NURBS honouring the end yaws; offline DE-NURBS when needed.

Inputs: ordered :class:`Waypoint` s (north_m, east_m, optional yaw_rad, acceptance radius),
:class:`PlanningLimits`, no-fly zones known in advance (:class:`ZoneSet`) and a seed. Output: one
:class:`LegPlan` per leg (a NurbsCurve from waypoint i to i + 1 plus whether it satisfies the
curvature and no-fly constraints, and flags). Pure and deterministic for a given seed.

Construction: cubic (degree 3), clamped uniform knots, n = clip(round(chord / 250 m) + 6, 8, 16)
control points: the three collinear start points [A, A + (2/3) l d_a, A + l d_a], the three goal
points mirrored at B, and the rest evenly spaced between them; weights 1, l = min(chord / 3,
3 min_turn_radius). With both yaws along the chord this is a straight line. If it violates the
curvature or no-fly constraints (checked with 5 m more zone margin and 3% less curvature than
online, so online re-sampling does not flag it), an offline LSHADE-COP run (the authors'
DE-NURBS: every interior control point and weight free, plus lambda1 and lambda2; cost =
length; larger budget) searches for a feasible path, seeded with lateral detours of the
straight path.
Unset yaws: the first waypoint takes the first chord's direction, the last the last chord's,
an intermediate one the bisector of its incoming and outgoing chords.

Bad input: fewer than two waypoints or non-finite coordinates raise ValueError; waypoints too
close together for the turn radius with the requested yaws do not raise: the least-violating
path found is returned with ``feasible=False`` and the flag ``"leg_infeasible"``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from companion.planning.basis import clamped_uniform_knots
from companion.planning.lshade import lshade_cop
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import CurveProblem, PlanningLimits
from companion.state import Waypoint
from mission.zones import ZoneSet

__all__ = [
    "Waypoint",
    "LegPlan",
    "resolve_yaws",
    "straight_leg",
    "plan_leg",
    "plan_legs",
    "offline_legs",
    "refine",
    "direct_from_cut",
]

DEGREE = 3


@dataclass(frozen=True)
class LegPlan:
    curve: NurbsCurve
    feasible: bool
    flags: tuple[str, ...]
    report: dict
    yaw_start_rad: float
    yaw_goal_rad: float


def resolve_yaws(waypoints: Sequence[Waypoint]) -> list[float]:
    """Yaw (rad) at every waypoint: the requested one, else from the chords (module doc)."""
    if len(waypoints) < 2:
        raise ValueError(f"waypoints: need at least 2, got {len(waypoints)}")
    pts = []
    for i, w in enumerate(waypoints):
        p = w.position_m
        if not np.all(np.isfinite(p)):
            raise ValueError(f"waypoints[{i}]: position must be finite, got {p}")
        if w.yaw_rad is not None and not np.isfinite(w.yaw_rad):
            raise ValueError(f"waypoints[{i}].yaw_rad must be finite or None")
        pts.append(p)
    chords = [pts[i + 1] - pts[i] for i in range(len(pts) - 1)]
    dirs = [np.arctan2(c[1], c[0]) for c in chords]
    out = []
    for i, w in enumerate(waypoints):
        if w.yaw_rad is not None:
            out.append(float(w.yaw_rad))
        elif i == 0:
            out.append(float(dirs[0]))
        elif i == len(waypoints) - 1:
            out.append(float(dirs[-1]))
        else:
            a, b = dirs[i - 1], dirs[i]
            out.append(float(np.arctan2(np.sin(a) + np.sin(b), np.cos(a) + np.cos(b))))
    return out


def n_ctrl_for(chord_m: float) -> int:
    return int(np.clip(round(chord_m / 250.0) + 6, 8, 16))


def straight_leg(
    a: np.ndarray, yaw_a: float, b: np.ndarray, yaw_b: float, min_turn_radius_m: float
) -> NurbsCurve:
    """The direct construction (module doc): straight when both yaws lie along the chord."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    chord = float(np.linalg.norm(b - a))
    n = n_ctrl_for(chord)
    lam = max(min(chord / 3.0, 3.0 * min_turn_radius_m), 1.0)
    da = np.array([np.cos(yaw_a), np.sin(yaw_a)])
    db = np.array([np.cos(yaw_b), np.sin(yaw_b)])
    start = [a, a + (2.0 / 3.0) * lam * da, a + lam * da]
    goal = [b - lam * db, b - (2.0 / 3.0) * lam * db, b]
    inner = np.linspace(0.0, 1.0, n - 4)[1:-1]
    mid = [start[2] + t * (goal[0] - start[2]) for t in inner]
    P = np.array(start + mid + goal)
    return NurbsCurve(P, np.ones(n), DEGREE, clamped_uniform_knots(n, DEGREE))


def refine(curve: NurbsCurve, n_target: int) -> NurbsCurve:
    """The same curve with knots inserted (Boehm) at the middle of its longest spans until it
    has ``n_target`` control points: identical geometry, more freedom for the optimiser."""
    p = curve.degree
    U = np.asarray(curve.knots, dtype=float)
    w = np.asarray(curve.weights, dtype=float)
    H = np.hstack([np.asarray(curve.control_points, dtype=float) * w[:, None], w[:, None]])
    P, w, U = _refine_kernel(H, U, p, int(n_target))
    return NurbsCurve(P, w, p, U)


@njit(cache=True)
def _refine_kernel(H, U, p, n_target):
    """:func:`refine` 's insertions on homogeneous points ``H`` (n, d + 1) and knots ``U``:
    the longest span (the first of equal ones) halved, each new point a * H[i] + (1 - a) *
    H[i - 1], until ``n_target`` points; returns (P = (w P) / w, w, knots)."""
    while H.shape[0] < n_target:
        k = 0
        for i in range(1, U.shape[0] - 1):  # np.argmax(np.diff(U)): the first largest
            if U[i + 1] - U[i] > U[k + 1] - U[k]:
                k = i
        u = 0.5 * (U[k] + U[k + 1])
        Q = np.empty((H.shape[0] + 1, H.shape[1]))
        Q[: k - p + 1] = H[: k - p + 1]
        Q[k + 1 :] = H[k:]
        for i in range(k - p + 1, k + 1):
            a = (u - U[i]) / (U[i + p] - U[i])
            for c in range(H.shape[1]):
                Q[i, c] = a * H[i, c] + (1.0 - a) * H[i - 1, c]
        H = Q
        V = np.empty(U.shape[0] + 1)
        V[: k + 1] = U[: k + 1]
        V[k + 1] = u
        V[k + 2 :] = U[k + 1 :]
        U = V
    d = H.shape[1] - 1
    P = np.empty((H.shape[0], d))
    for i in range(H.shape[0]):
        for c in range(d):
            P[i, c] = H[i, c] / H[i, d]
    return P, H[:, d].copy(), U


def kept_start(tail: NurbsCurve | None):
    """What a fresh curve from a cut keeps of ``tail``: its planar control points and weights
    (the first three of each fix C(0), C'(0) and C''(0) of a clamped cubic) and its first two
    interior knots ``u4, u5``, as ``(cp, w, u4, u5)``; None when the tail is not a cubic with
    at least 7 control points and two distinct interior knots there."""
    if tail is None or tail.n_ctrl < 7 or tail.degree != DEGREE:
        return None
    U = np.asarray(tail.knots, dtype=float)
    u4, u5 = float(U[4]), float(U[5])
    if not 0.0 < u4 < u5 < 1.0:
        return None
    cp = np.asarray(tail.control_points, dtype=float)[:, :2]
    w = np.asarray(tail.weights, dtype=float)
    return cp, w, u4, u5


_FRACTIONS: dict[int, np.ndarray] = {}


def _inner_fractions(num: int) -> np.ndarray:
    """``np.linspace(0.0, 1.0, num)[1:-1]``, computed once per ``num``."""
    t = _FRACTIONS.get(num)
    if t is None:
        t = np.linspace(0.0, 1.0, num)[1:-1].copy()
        t.setflags(write=False)
        _FRACTIONS[num] = t
    return t


def direct_from_cut(
    tail: NurbsCurve | None, goal: np.ndarray, yaw_goal: float, min_turn_radius_m: float
) -> NurbsCurve | None:
    """A fresh direct path from a cut curve's start to ``goal`` (arriving on ``yaw_goal``).

    Keeps the tail's first three control points and weights and its first two interior knots,
    which alone fix C(0), C'(0) and C''(0) of a clamped cubic (so the cut stays continuous in
    position, tangent and curvature), then runs straight to the goal's collinear end points.
    None when the tail has fewer than 7 control points (no two interior knots to keep).
    """
    kept = kept_start(tail)
    if kept is None:
        return None
    cp, w, u4, u5 = kept
    goal = np.asarray(goal, dtype=float)
    d = np.array([np.cos(yaw_goal), np.sin(yaw_goal)])
    to_goal = goal - cp[2]
    dist = math.sqrt(to_goal.dot(to_goal))  # np.linalg.norm
    n = min(max(round(dist / 250.0) + 6, 7), 16)
    lam = max(min(dist / 3.0, 3.0 * min_turn_radius_m), 1.0)
    P = np.empty((n, 2))  # the tail's first three, the straight run, the goal's three
    P[:3] = cp[:3]
    P[n - 3] = goal - lam * d
    P[n - 2] = goal - (2.0 / 3.0) * lam * d
    P[n - 1] = goal
    P[3 : n - 3] = cp[2] + _inner_fractions(n - 4)[:, None] * (P[n - 3] - cp[2])
    weights = np.ones(n)
    weights[:3] = w[:3]
    knots = np.empty(n + 4)  # interior knots: u4, u5, then uniform to 1
    knots[:4] = 0.0
    knots[4:6] = (u4, u5)
    knots[6:n] = np.linspace(u5, 1.0, n - 4)[1:-1]
    knots[n:] = 1.0
    try:
        return NurbsCurve(P, weights, DEGREE, knots)
    except ValueError:
        return None


def _detours(problem: CurveProblem, offsets_m: Sequence[float]) -> np.ndarray:
    """Initial candidates: the free points pushed sideways by a sine-shaped bump."""
    k = problem.k
    P = problem.P0
    chord = P[-1] - P[0]
    normal = np.array([-chord[1], chord[0]]) / max(np.linalg.norm(chord), 1e-9)
    frac = np.sin(np.pi * (np.arange(k) + 1) / (k + 1))
    rows = []
    for off in offsets_m:
        x = problem.x0.copy()
        x[: 2 * k] = (off * frac[:, None] * normal[None, :]).reshape(-1)
        rows.append(x)
    return np.clip(np.array(rows), problem.bounds[:, 0], problem.bounds[:, 1])


def plan_leg(
    a: np.ndarray,
    yaw_a: float,
    b: np.ndarray,
    yaw_b: float,
    limits: PlanningLimits,
    zones: ZoneSet | None = None,
    *,
    seed: int = 0,
    max_evals: int = 30000,
) -> LegPlan:
    """One leg from ``a`` (yaw_a) to ``b`` (yaw_b); see the module docstring."""
    base = straight_leg(a, yaw_a, b, yaw_b, limits.min_turn_radius_m)
    chord = float(np.linalg.norm(np.asarray(b) - np.asarray(a)))
    # planned with a little extra margin, so that re-sampling the path online after cuts
    # (different sample positions) never finds a spurious violation of a few centimetres
    offline = replace(
        limits,
        dp_weight=0.0,
        dp_bound_m=max(chord, 500.0),
        zone_margin_m=limits.zone_margin_m + 5.0,
        zone_min_clearance_m=None,  # the offline path keeps all of it: no buffer to use
        kappa_plan_fraction=0.97 * limits.kappa_plan_fraction,
        # no traffic offline, so nothing to rank zones before: weighting them only moved the
        # search to other optima (crowded's leg 1 went round a zone the other way, away from
        # the traffic the scenario was drawn for)
        zone_weight=1.0,
    )
    problem = CurveProblem(
        base,
        offline,
        start_pose=(np.asarray(a), yaw_a),
        goal_pose=(np.asarray(b), yaw_b),
        zones=zones,
        lam_bounds_m=(10.0, max(60.0, 0.6 * chord, 4.0 * limits.min_turn_radius_m)),
    )
    rep = problem.report(problem.x0)
    if rep["feasible"]:
        return LegPlan(base, True, (), rep, yaw_a, yaw_b)
    offs = [s * o for o in (100.0, 200.0, 400.0, 700.0) for s in (1.0, -1.0)]
    init = np.vstack([problem.x0[None, :], _detours(problem, offs)])
    result = lshade_cop(
        problem.evaluate,
        problem.bounds,
        max_evals=max_evals,
        seed=seed,
        x0=problem.x0,
        init_population=init,
        init_sigma=0.05,
        pop_init_factor=max(4.0, 80.0 / problem.dim),
    )
    curve = problem.curve(result.x)
    rep = problem.report(result.x)
    flags = () if rep["feasible"] else ("leg_infeasible",)
    return LegPlan(curve, rep["feasible"], flags, rep, yaw_a, yaw_b)


def plan_legs(
    waypoints: Sequence[Waypoint],
    limits: PlanningLimits,
    zones: ZoneSet | None = None,
    *,
    seed: int = 0,
    max_evals: int = 30000,
) -> list[LegPlan]:
    """Initial paths for every leg, in order (leg i joins waypoints i and i + 1)."""
    yaws = resolve_yaws(waypoints)
    rng = np.random.default_rng(seed)
    legs = []
    for i in range(len(waypoints) - 1):
        a, b = waypoints[i].position_m, waypoints[i + 1].position_m
        if np.linalg.norm(b - a) < 1.0:
            raise ValueError(f"waypoints[{i + 1}]: coincides with waypoints[{i}]")
        legs.append(
            plan_leg(
                a,
                yaws[i],
                b,
                yaws[i + 1],
                limits,
                zones,
                seed=int(rng.integers(2**31)),
                max_evals=max_evals,
            )
        )
    return legs


_LEGS_CACHE: dict = {}
LEGS_CACHE_SIZE = 256


def offline_legs(
    waypoints: tuple[Waypoint, ...],
    limits: PlanningLimits,
    zones: ZoneSet,
    *,
    seed: int,
    max_evals: int,
) -> list[LegPlan]:
    """``plan_legs`` of the mission, remembered for the last ``LEGS_CACHE_SIZE`` missions of
    this process: the offline search (up to ``offline_evals`` evaluations per leg that needs
    it, seconds) is a pure function of these arguments -- traffic plays no part, so neither
    does ``use_vo`` -- and a campaign flies each encounter once per arm. The legs are
    immutable; the same seed gives the same legs whether computed or remembered."""
    try:
        key = (tuple(waypoints), replace(limits, use_vo=True), zones, seed, max_evals)
        hash(key)
    except TypeError:  # an unhashable part: compute every time
        return plan_legs(waypoints, limits, zones, seed=seed, max_evals=max_evals)
    legs = _LEGS_CACHE.get(key)
    if legs is None:
        legs = plan_legs(waypoints, limits, zones, seed=seed, max_evals=max_evals)
        if len(_LEGS_CACHE) >= LEGS_CACHE_SIZE:
            _LEGS_CACHE.pop(next(iter(_LEGS_CACHE)))
        _LEGS_CACHE[key] = legs
    return list(legs)
