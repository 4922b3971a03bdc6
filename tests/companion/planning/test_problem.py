"""The online planning problem: encoding, continuity at the cut, constraints against oracles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from companion.planning.initial_path import plan_leg, straight_leg
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import CurveProblem, Intruders, PlanningLimits
from mission.zones import ZoneSet

LIM = PlanningLimits()
GOAL = (np.array([1500.0, 800.0]), np.pi / 2)


@pytest.fixture(scope="module")
def curved_tail():
    leg = plan_leg(np.zeros(2), 0.0, GOAL[0], GOAL[1], LIM, max_evals=3000, seed=1)
    assert leg.feasible
    s_cut = 0.13
    _, tail = leg.curve.split(s_cut)
    return leg.curve, s_cut, tail


def _random_candidates(problem, n, seed, scale_m=40.0):
    rng = np.random.default_rng(seed)
    k = problem.k
    sig = np.r_[[scale_m] * (2 * k), [0.15] * k, [scale_m] * (problem.dim - 3 * k)]
    X = problem.x0 + rng.normal(0.0, 1.0, (n, problem.dim)) * sig
    return np.clip(X, problem.bounds[:, 0], problem.bounds[:, 1])


def test_zero_variation_is_the_base_curve(curved_tail):
    _, _, tail = curved_tail
    p = CurveProblem(tail, LIM, goal_pose=GOAL, max_free=6)
    c = p.curve(p.x0)
    s = np.linspace(0, 1, 101)
    assert np.allclose(c.evaluate(s), tail.evaluate(s), atol=1e-9)
    assert p.dim == 3 * 6 + 1
    rep = p.report(p.x0)
    assert rep["length_m"] == pytest.approx(tail.length(), rel=2e-4)
    assert rep["cost"] == pytest.approx(rep["length_m"])  # no variation, no penalty


def test_cut_point_position_tangent_and_curvature_preserved(curved_tail):
    full, s_cut, tail = curved_tail
    p = CurveProblem(tail, LIM, goal_pose=GOAL, max_free=6)
    X = _random_candidates(p, 30, 2, scale_m=150.0)
    c0, d0 = full.evaluate(s_cut), full.derivative(s_cut)
    k0 = full.curvature(s_cut)
    for x in X:
        c = p.curve(x)
        assert np.allclose(c.evaluate(0.0), c0, atol=1e-8)
        d = c.derivative(0.0)
        assert np.allclose(d / np.linalg.norm(d), d0 / np.linalg.norm(d0), atol=1e-9)
        assert c.curvature(0.0) == pytest.approx(k0, rel=1e-7, abs=1e-12)
        # the goal end keeps its position and yaw for every lambda2
        g = c.derivative(1.0)
        assert np.allclose(c.evaluate(1.0), GOAL[0], atol=1e-8)
        assert np.allclose(g / np.linalg.norm(g), [0.0, 1.0], atol=1e-9)


def _circle(radius):
    h = np.sqrt(0.5)
    pts = radius * np.array(
        [[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]], float
    )
    w = np.array([1, h, 1, h, 1, h, 1, h, 1])
    knots = np.array([0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1])
    return NurbsCurve(pts, w, 2, knots)


@pytest.mark.parametrize("radius", [100.0, 111.2, 200.0])
def test_curvature_constraint_against_an_analytic_circle(radius):
    p = CurveProblem(_circle(radius), LIM)
    rep = p.report(p.x0)
    assert rep["max_kappa_per_m"] == pytest.approx(1.0 / radius, rel=1e-9)
    assert rep["length_m"] == pytest.approx(2 * np.pi * radius, rel=2e-3)  # chords: a bit short
    _, g = p.evaluate(p.x0[None, :])
    excess = 100.0 * (1.0 / radius / LIM.kappa_plan_per_m - 1.0)  # same at every sample
    if excess > 0:
        assert g[0, 0] == pytest.approx(excess * p.s.size, rel=1e-6)
    else:
        assert g[0, 0] == pytest.approx(excess, rel=1e-6)
    assert rep["feasible"] == (radius >= 1.0 / LIM.kappa_plan_per_m)


def test_sampled_curvature_maximum_within_one_percent_of_true(curved_tail):
    """Oracle: a 20001-point grid refined by a bounded scalar search around its maximum."""
    _, _, tail = curved_tail
    p = CurveProblem(tail, LIM, goal_pose=GOAL, max_free=6)
    X = _random_candidates(p, 120, 3)
    kappa = p._terms(X)[4]
    grid = np.linspace(0.0, 1.0, 20001)
    checked = 0
    for x, sampled in zip(X, kappa.max(axis=1), strict=True):
        c = p.curve(x)
        kd = c.curvature(grid)
        j = int(np.argmax(kd))
        lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
        r = minimize_scalar(
            lambda s, c=c: -c.curvature(float(np.clip(s, 0, 1))),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        true = max(kd[j], -r.fun)
        if true > 2.0 * LIM.kappa_max_per_m:
            continue  # far outside the feasible region: the constraint is violated anyway
        checked += 1
        assert sampled <= true * (1 + 1e-6)  # samples cannot beat the dense oracle
        assert sampled >= 0.99 * true, (sampled, true)
    assert checked >= 40


def _straight_tail():
    base = straight_leg(np.zeros(2), 0.0, np.array([2000.0, 0.0]), 0.0, 100.0)
    return base.split(0.02)[1]


def _intruders(pos, vel, r=LIM.vo_radius_m):
    pos = np.atleast_2d(np.asarray(pos, float))
    return Intruders(pos, np.atleast_2d(np.asarray(vel, float)), np.full(len(pos), r))


def test_vo_constraint_uses_predicted_positions():
    tail = _straight_tail()
    x0 = None
    # head-on along the path, 1000 m away, closing at 48 m/s: conflict within tau = 20 s
    p = CurveProblem(
        tail,
        LIM,
        goal_pose=(np.array([2000.0, 0.0]), 0.0),
        intruders=_intruders((1040, 0), (-25, 0)),
    )
    x0 = p.x0
    assert p.evaluate(x0[None])[1][0, 2] > 0
    # the same intruder moving away faster than us: no conflict
    p = CurveProblem(
        tail,
        LIM,
        goal_pose=(np.array([2000.0, 0.0]), 0.0),
        intruders=_intruders((1040, 0), (40, 0)),
    )
    assert p.evaluate(x0[None])[1][0, 2] <= 0
    # crossing, timed to be at (400, 0) when we are (t = 15.7 s < tau): conflict; the same
    # track 30 s later: none
    t_meet = (400 - 40) / LIM.airspeed_m_s
    for delay, conflict in ((0.0, True), (30.0, False)):
        start = (400.0, 25.0 * (t_meet + delay))
        p = CurveProblem(
            tail,
            LIM,
            goal_pose=(np.array([2000.0, 0.0]), 0.0),
            intruders=_intruders(start, (0, -25)),
        )
        assert (p.evaluate(x0[None])[1][0, 2] > 0) == conflict


def test_static_obstacles_when_vo_is_off():
    tail = _straight_tail()
    lim = PlanningLimits(use_vo=False)
    goal = (np.array([2000.0, 0.0]), 0.0)
    # an intruder sitting 60 m beside the path violates; one moving onto the path does not
    p = CurveProblem(tail, lim, goal_pose=goal, intruders=_intruders((900, 60), (0, 0)))
    assert p.evaluate(p.x0[None])[1][0, 2] > 0
    p = CurveProblem(tail, lim, goal_pose=goal, intruders=_intruders((900, 400), (0, -25)))
    assert p.evaluate(p.x0[None])[1][0, 2] <= 0


def test_zone_constraint_is_the_min_clearance_and_the_buffer_to_r_safe_a_cost():
    # a straight curve passing a circular zone at a clearance of 0, 20, 55 and 65 m: g1 holds
    # from zone_min_clearance_m (25 m) on; from there to R_safe + zone margin (60 m) each metre
    # into the buffer costs zone_buffer_weight metres of length; without a minimum clearance
    # (None) the whole 60 m is the constraint
    tail = _straight_tail()
    goal = (np.array([2000.0, 0.0]), 0.0)
    assert LIM.zone_hard_clearance_m == 25.0 and LIM.zone_clearance_m == 60.0
    no_buffer = PlanningLimits(zone_min_clearance_m=None)
    base = CurveProblem(tail, LIM, goal_pose=goal)
    length = base.report(base.x0)["cost"]
    for clearance, feasible, buffer_m, feasible_without in (
        (0.0, False, 35.0, False),
        (20.0, False, 35.0, False),
        (55.0, True, 5.0, False),
        (65.0, True, 0.0, True),
    ):
        zones = ZoneSet.from_specs([("circle", 1000.0, 150.0 + clearance, 150.0)])
        p = CurveProblem(tail, LIM, goal_pose=goal, zones=zones)
        r = p.report(p.x0)
        assert r["feasible"] == feasible, clearance
        assert r["cost"] == pytest.approx(length + LIM.zone_buffer_weight * buffer_m, abs=0.01)
        strict = CurveProblem(tail, no_buffer, goal_pose=goal, zones=zones)
        assert strict.report(strict.x0)["feasible"] == feasible_without, clearance
        assert strict.report(strict.x0)["cost"] == pytest.approx(length)
    for bad in (dict(zone_min_clearance_m=-1.0), dict(zone_buffer_weight=float("nan"))):
        with pytest.raises(ValueError, match=next(iter(bad))):
            PlanningLimits(**bad)


def test_zone_violation_outweighs_traffic_violation_in_the_sum():
    # best effort compares summed violations: a curve 5 m inside a zone's clearance must count
    # as worse than one that misses an intruder's VO radius by tens of metres
    tail = _straight_tail()
    goal = (np.array([2000.0, 0.0]), 0.0)
    zones = ZoneSet.from_specs([("circle", 1000.0, 150.0 + 20.0, 150.0)])
    g = {}
    for weight in (1.0, LIM.zone_weight):
        lim = PlanningLimits(zone_weight=weight)
        p = CurveProblem(tail, lim, goal_pose=goal, zones=zones)
        g[weight] = p.evaluate(p.x0[None])[1][0]
    assert LIM.zone_weight >= 100.0
    assert g[LIM.zone_weight][1] == pytest.approx(LIM.zone_weight * g[1.0][1]) and g[1.0][1] > 0
    assert np.array_equal(np.delete(g[LIM.zone_weight], 1), np.delete(g[1.0], 1))
    traffic = CurveProblem(tail, LIM, goal_pose=goal, intruders=_intruders((900, 30), (-23, 0)))
    g_traffic = traffic.evaluate(traffic.x0[None])[1][0, 2]
    assert g[1.0][1] < g_traffic < g[LIM.zone_weight][1]
    # feasibility itself is unchanged: a clear curve stays clear
    clear = ZoneSet.from_specs([("circle", 1000.0, 150.0 + 65.0, 150.0)])
    p = CurveProblem(tail, LIM, goal_pose=goal, zones=clear)
    assert p.report(p.x0)["feasible"]
    with pytest.raises(ValueError, match="zone_weight"):
        PlanningLimits(zone_weight=0.5)


def test_batched_evaluation_matches_row_by_row(curved_tail):
    _, _, tail = curved_tail
    zones = ZoneSet.from_specs([("circle", 700.0, 500.0, 100.0)])
    p = CurveProblem(
        tail,
        LIM,
        goal_pose=GOAL,
        zones=zones,
        intruders=_intruders([(900, 300), (400, 700)], [(-20, 0), (0, -20)]),
        max_free=6,
    )
    X = _random_candidates(p, 16, 4, scale_m=100.0)
    f, g = p.evaluate(X)
    assert f.shape == (16,) and g.shape == (16, 4)
    for i in range(16):
        fi, gi = p.evaluate(X[i : i + 1])
        assert np.allclose(fi, f[i]) and np.allclose(gi, g[i])


def test_length_cap_bounds_how_far_a_curve_may_wander():
    # a straight 2 km tail: the cap is 1.5 x (way to the goal + one full turn)
    tail = _straight_tail()
    goal = (np.array([2000.0, 0.0]), 0.0)
    p = CurveProblem(tail, LIM, goal_pose=goal, max_free=6)
    way = 2000.0 - float(tail.evaluate(0.0)[0])
    assert p.length_cap_m == pytest.approx(1.5 * (way + 2 * np.pi * LIM.min_turn_radius_m))
    g_len = p.evaluate(p.x0[None])[1][0, 3]
    assert g_len == pytest.approx(0.1 * (p.report(p.x0)["length_m"] - p.length_cap_m))
    assert g_len < 0
    # a tighter cap (the way plus one turn) and the free points pushed 400 m sideways,
    # alternately left and right: a zig-zag longer than the cap
    p = CurveProblem(tail, PlanningLimits(length_cap_factor=1.0), goal_pose=goal, max_free=6)
    x = p.x0.copy()
    k = p.k
    side = np.where(np.arange(k) % 2 == 0, 1.0, -1.0)
    x[1 : 2 * k : 2] = 400.0 * side
    rep = p.report(x)
    assert rep["length_m"] > p.length_cap_m
    assert not rep["feasible"]
    assert p.evaluate(x[None])[1][0, 3] == pytest.approx(0.1 * (rep["length_m"] - p.length_cap_m))
    # without a goal pose (an offline leg being built) there is no cap
    assert not np.isfinite(CurveProblem(tail, LIM).length_cap_m)


def _kernel_cases(curved_tail):
    """Problems covering every branch of the compiled evaluation: start and goal handles,
    zones, intruders with VO on and off, the VO window options, no intruders."""
    _, _, tail = curved_tail
    zones = ZoneSet.from_specs(
        [
            ("circle", 700.0, 300.0, 120.0),
            ("polygon", [(1100.0, 500.0), (1250.0, 520.0), (1200.0, 700.0)]),
        ]
    )
    intr = _intruders([[400.0, 250.0], [900.0, 100.0]], [[-20.0, 5.0], [0.0, 30.0]])
    leg = straight_leg(np.zeros(2), 0.3, np.array([1200.0, 900.0]), 0.9, LIM.min_turn_radius_m)
    lims = [
        LIM,
        PlanningLimits(use_vo=False),
        PlanningLimits(vo_whole_path=True),
        PlanningLimits(vo_remaining_horizon=False),
    ]
    for lim in lims:
        yield CurveProblem(tail, lim, goal_pose=GOAL, max_free=6, zones=zones, intruders=intr)
        yield CurveProblem(tail, lim, goal_pose=GOAL, intruders=intr)
    yield CurveProblem(tail, LIM, goal_pose=GOAL, max_free=6)
    yield CurveProblem(
        leg,
        LIM,
        start_pose=(np.zeros(2), 0.3),
        goal_pose=(np.array([1200.0, 900.0]), 0.9),
        zones=zones,
        intruders=intr,
    )


def test_compiled_evaluation_matches_the_numpy_reference(curved_tail):
    """The fused kernel (``evaluate``) against the term-by-term numpy (``evaluate_numpy``),
    on candidates from gentle to wild (cusps and loops included)."""
    n_cases = 0
    for case, p in enumerate(_kernel_cases(curved_tail)):
        for j, scale in enumerate((5.0, 60.0, 400.0)):
            X = _random_candidates(p, 25, 100 * case + j, scale_m=scale)
            f1, g1 = p.evaluate(X)
            f2, g2 = p.evaluate_numpy(X)
            np.testing.assert_allclose(f1, f2, rtol=1e-10, atol=1e-8)
            np.testing.assert_array_equal(np.isfinite(g1), np.isfinite(g2))
            fin = np.isfinite(g2)
            np.testing.assert_allclose(g1[fin], g2[fin], rtol=1e-8, atol=1e-6)
            assert np.array_equal(g1 > 0.0, g2 > 0.0)
            n_cases += 1
    assert n_cases == 30


def test_undefined_samples_count_as_violations():
    """NaN margins (a degenerate curve) aggregate to +inf in both implementations."""
    from companion.planning.kernels import aggregate_rows
    from companion.planning.problem import _aggregate

    v = np.array([[-3.0, np.nan, -1.0], [-3.0, -2.0, -np.inf], [-np.inf, -np.inf, -np.inf]])
    expect = [np.inf, -2.0, -1.0]
    np.testing.assert_array_equal(_aggregate(v), expect)
    np.testing.assert_array_equal(aggregate_rows(v), expect)
