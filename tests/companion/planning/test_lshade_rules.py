"""Feasibility rules and success-history mechanics of LSHADE-COP on tiny populations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.planning.lshade import (
    LshadeCopSolver,
    feasibility_order,
    midpoint_repair,
    pbest_pool,
    trial_wins,
    violation_of,
)

INF = np.inf


def test_violation_is_the_sum_of_positive_parts() -> None:
    g = np.array([[-1.0, 0.0, 2.0, 0.5], [-3.0, -1.0, -0.1, 0.0]])
    np.testing.assert_array_equal(violation_of(g), [2.5, 0.0])
    assert violation_of(np.zeros((3, 0))).tolist() == [0.0, 0.0, 0.0]


def test_trial_wins_follows_debs_rules() -> None:
    # columns: (f_trial, v_trial, f_parent, v_parent, expected)
    cases = [
        (1.0, 0.0, 2.0, 0.0, True),  # both feasible, better
        (2.0, 0.0, 2.0, 0.0, True),  # both feasible, equal: replaces
        (3.0, 0.0, 2.0, 0.0, False),  # both feasible, worse
        (9.0, 0.0, -5.0, 1.0, True),  # feasible beats infeasible whatever f
        (-9.0, 0.1, 5.0, 0.0, False),  # infeasible never replaces feasible
        (9.0, 0.5, -9.0, 1.0, True),  # both infeasible: less violation wins
        (-9.0, 1.5, 9.0, 1.0, False),  # both infeasible: more violation loses
        (1.0, 1.0, 2.0, 1.0, True),  # equal violation: f breaks the tie
        (1.0, 5.0, 1.0, INF, True),  # finite violation beats a NaN-marked parent
    ]
    f_t, v_t, f_p, v_p, expected = (np.array(c) for c in zip(*cases, strict=True))
    np.testing.assert_array_equal(trial_wins(f_t, v_t, f_p, v_p), expected.astype(bool))


def test_feasibility_order_puts_feasible_by_f_then_infeasible_by_violation() -> None:
    f = np.array([5.0, -1.0, 3.0, -10.0, 0.0, 2.0])
    v = np.array([0.0, 2.0, 0.0, 0.5, 0.0, 2.0])
    assert feasibility_order(f, v).tolist() == [4, 2, 0, 3, 1, 5]


def test_pbest_pool_is_restricted_to_feasible_members_when_any() -> None:
    f = np.arange(20, dtype=float)[::-1]  # member 19 has the lowest f
    v = np.ones(20)
    v[[3, 7]] = 0.0  # two feasible members
    assert sorted(pbest_pool(f, v, 0.5).tolist()) == [3, 7]
    v[:] = 1.0
    v[5] = 0.0
    assert pbest_pool(f, v, 0.5).tolist() == [5]  # a lone feasible member is the only p-best
    v = np.arange(20, dtype=float)  # none feasible: top by violation
    assert pbest_pool(f, v + 1, 0.11).tolist() == [0, 1]  # max(2, round(0.11 * 20) = 2)
    v = np.zeros(20)
    assert pbest_pool(f, v, 0.2).tolist() == [19, 18, 17, 16]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), m=st.integers(1, 3))
def test_no_member_ever_gets_worse_under_the_rules(seed: int, m: int) -> None:
    # Random linear constraints on a tiny population; with a huge budget the population size stays
    # fixed, so slot i is always the same lineage: its (violation, f) never gets worse, and a
    # feasible member stays feasible.
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, 3))
    b = rng.normal(size=m)
    c = rng.normal(size=3)

    def fun(X):
        return X @ c, X @ A.T - b

    solver = LshadeCopSolver(
        fun, [[-2, 2]] * 3, max_evals=10**9, rng=rng, pop_init_factor=2, pop_min=4
    )
    assert solver.X.shape == (6, 3)
    for _ in range(15):
        f0, v0 = solver.f.copy(), solver.v.copy()
        solver.step()
        assert solver.X.shape == (6, 3)
        assert np.all((solver.v < v0) | ((solver.v == v0) & (solver.f <= f0)))
        assert np.all(solver.v[v0 == 0] == 0)


def test_memories_start_at_half_and_follow_the_weighted_lehmer_mean() -> None:
    solver = LshadeCopSolver(
        lambda X: (X.sum(axis=1), np.zeros((X.shape[0], 0))),
        [[0, 1]] * 2,
        max_evals=1000,
        rng=np.random.default_rng(0),
        memory_size=3,
    )
    np.testing.assert_array_equal(solver.memory_f, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(solver.memory_cr, [0.5, 0.5, 0.5])
    s_f = np.array([0.2, 0.8])
    s_cr = np.array([0.5, 1.0])
    delta = np.array([1.0, 3.0])  # improvements: weights 0.25, 0.75
    solver._update_memory(s_f, s_cr, delta)
    assert solver.memory_f[0] == pytest.approx((0.25 * 0.04 + 0.75 * 0.64) / (0.05 + 0.6))
    assert solver.memory_cr[0] == pytest.approx((0.25 * 0.25 + 0.75 * 1.0) / (0.125 + 0.75))
    # all successful CR = 0: the slot becomes terminal and stays so
    solver._update_memory(s_f, np.zeros(2), delta)
    solver._update_memory(s_f, s_cr, delta)
    solver._update_memory(s_f, s_cr, delta)  # wraps to slot 0 again (H = 3)
    assert np.isnan(solver.memory_cr[1])
    solver._k = 1
    solver._update_memory(s_f, s_cr, delta)
    assert np.isnan(solver.memory_cr[1])


def test_terminal_memory_forces_cr_zero_and_f_stays_in_zero_one() -> None:
    solver = LshadeCopSolver(
        lambda X: (X.sum(axis=1), np.zeros((X.shape[0], 0))),
        [[0, 1]] * 2,
        max_evals=1000,
        rng=np.random.default_rng(1),
    )
    solver.memory_cr[:] = np.nan
    solver.memory_f[:] = 0.01  # Cauchy draws around 0.01 often fall <= 0 and are redrawn
    F, cr = solver._sample_parameters(5000)
    assert np.all(cr == 0.0)
    assert np.all((F > 0.0) & (F <= 1.0))
    solver.memory_cr[:] = 0.5
    solver.memory_f[:] = 0.99
    F, cr = solver._sample_parameters(5000)
    assert np.all((cr >= 0) & (cr <= 1)) and abs(np.median(cr) - 0.5) < 0.02
    assert np.mean(F == 1.0) > 0.3  # capped at 1


def test_out_of_bounds_components_go_to_the_midpoint_with_the_parent() -> None:
    lo = np.array([0.0, -1.0, 2.0])
    hi = np.array([1.0, 1.0, 2.0])
    X = np.array([[0.2, 0.5, 2.0], [1.0, -1.0, 2.0]])
    U = np.array([[-3.0, 7.0, 2.0], [0.5, 0.9, 1.0]])
    expected = np.array([[0.1, 0.75, 2.0], [0.5, 0.9, 2.0]])
    np.testing.assert_array_equal(midpoint_repair(U, X, lo, hi), expected)
