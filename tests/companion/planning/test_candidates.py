"""Warm-start candidates: the detour bump's shape and curvature, the population's layout."""

from __future__ import annotations

import numpy as np
import pytest

from companion.planning.candidates import detour_profile, warm_start_population
from companion.planning.initial_path import straight_leg
from companion.planning.problem import CurveProblem, PlanningLimits

LIM = PlanningLimits()


def _population(problem, seed):
    return warm_start_population(
        problem,
        pop_size=20,
        detour_offsets_m=(60.0, 120.0),
        init_sigma=0.02,
        rng=np.random.default_rng(seed),
    )


def test_detour_profile_is_zero_at_both_ends_and_within_its_curvature_budget():
    a = np.linspace(0.0, 800.0, 4001)
    budget = 0.5 * LIM.kappa_plan_per_m
    for amp in (20.0, 60.0, 320.0):
        y = detour_profile(a, 800.0, amp, budget)
        assert y[0] == pytest.approx(0.0) and y[-1] == pytest.approx(0.0, abs=1e-9)
        assert 0.0 < y.max() <= amp + 1e-9
        # curvature of a gentle lateral offset ~ |y''|
        d2 = np.gradient(np.gradient(y, a), a)
        assert np.abs(d2).max() <= budget * 1.02
    # the big one does not fit in 800 m: it shrinks to the largest bump that does
    assert detour_profile(a, 800.0, 320.0, budget).max() < 320.0
    assert np.all(detour_profile(a, 0.0, 60.0, budget) == 0.0)


def test_population_starts_with_the_base_and_its_detours_keep_the_curvature_limit():
    base = straight_leg(np.zeros(2), 0.0, np.array([2000.0, 0.0]), 0.0, 100.0).split(0.02)[1]
    problem = CurveProblem(base, LIM, goal_pose=(np.array([2000.0, 0.0]), 0.0), max_free=6)
    X = _population(problem, seed=3)
    assert X.shape == (20, problem.dim)
    assert np.array_equal(X[0], np.clip(problem.x0, *problem.bounds.T))
    _, g = problem.evaluate(X)
    detours = X[1:5]
    # each detour pair goes to both sides and is curvature-feasible
    lateral = detours[:, 1 : 2 * problem.k : 2].sum(axis=1)
    assert (lateral > 0).sum() == 2 and (lateral < 0).sum() == 2
    assert np.all(g[1:5, 0] <= 0.0)
    # the same generator state gives the same population
    assert np.array_equal(X, _population(problem, seed=3))
