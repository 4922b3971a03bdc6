"""LSHADE-COP behaviour: determinism, exact budget, bounds, deadline, warm start, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.bench.cec2006 import PROBLEMS
from companion.planning import LshadeResult, lshade_cop
from companion.planning.lshade import X0_FRACTION, LshadeCopSolver

BOX3 = np.array([[-5.0, 5.0], [-2.0, 3.0], [0.0, 10.0]])


def sphere_with_disc(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f = |x - (4, 2, 1)|^2, feasible iff |x| <= 3: the optimum is on the constraint boundary."""
    f = ((X - np.array([4.0, 2.0, 1.0])) ** 2).sum(axis=1)
    g = (X**2).sum(axis=1) - 9.0
    return f, g[:, None]


class Recorder:
    """Wraps fun; keeps every batch it was called with."""

    def __init__(self, fun):
        self.fun = fun
        self.batches: list[np.ndarray] = []

    def __call__(self, X):
        self.batches.append(X.copy())
        return self.fun(X)

    @property
    def rows(self) -> int:
        return sum(b.shape[0] for b in self.batches)


class FakeClock:
    def __init__(self, step: float = 1.0) -> None:
        self.t = 0.0
        self.step = step
        self.calls = 0

    def __call__(self) -> float:
        self.calls += 1
        t = self.t
        self.t += self.step
        return t


def test_same_seed_repeats_exactly_and_different_seeds_differ() -> None:
    a = lshade_cop(sphere_with_disc, BOX3, max_evals=1500, seed=11)
    b = lshade_cop(sphere_with_disc, BOX3, max_evals=1500, seed=11)
    c = lshade_cop(sphere_with_disc, BOX3, max_evals=1500, seed=12)
    assert isinstance(a, LshadeResult)
    np.testing.assert_array_equal(a.x, b.x)
    assert (a.fun, a.violation, a.nfev, a.nit) == (b.fun, b.violation, b.nfev, b.nit)
    assert not np.array_equal(a.x, c.x)


def test_generator_seed_is_used_and_consumed() -> None:
    a = lshade_cop(sphere_with_disc, BOX3, max_evals=1500, seed=np.random.default_rng(5))
    b = lshade_cop(sphere_with_disc, BOX3, max_evals=1500, seed=np.random.default_rng(5))
    np.testing.assert_array_equal(a.x, b.x)
    rng = np.random.default_rng(5)
    first = lshade_cop(sphere_with_disc, BOX3, max_evals=1500, seed=rng)
    second = lshade_cop(sphere_with_disc, BOX3, max_evals=1500, seed=rng)
    np.testing.assert_array_equal(first.x, a.x)
    assert not np.array_equal(second.x, a.x)


@pytest.mark.parametrize("max_evals", [54, 55, 1001, 2777])
def test_nfev_is_exact_and_fun_sees_one_batch_per_generation(max_evals: int) -> None:
    rec = Recorder(sphere_with_disc)
    res = lshade_cop(rec, BOX3, max_evals=max_evals, seed=1)
    assert res.nfev == max_evals == rec.rows
    assert res.stop_reason == "max_evals"
    assert len(rec.batches) == res.nit + 1  # initial population + one call per generation
    assert rec.batches[0].shape == (18 * 3, 3)
    sizes = [b.shape[0] for b in rec.batches[1:-1]]
    assert sizes == sorted(sizes, reverse=True)  # linear population size reduction
    assert min(sizes, default=4) >= 4


def test_every_evaluated_point_lies_inside_the_bounds() -> None:
    rec = Recorder(sphere_with_disc)
    res = lshade_cop(rec, BOX3, max_evals=4000, seed=2)
    X = np.vstack(rec.batches)
    assert np.all(X >= BOX3[:, 0]) and np.all(X <= BOX3[:, 1])
    assert np.all(res.x >= BOX3[:, 0]) and np.all(res.x <= BOX3[:, 1])


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dim=st.integers(1, 4),
    extra=st.integers(0, 400),
    data=st.data(),
)
def test_property_budget_and_bounds_hold_for_random_boxes(seed, dim, extra, data) -> None:
    lo = np.array(data.draw(st.lists(st.floats(-1e3, 1e3), min_size=dim, max_size=dim)))
    width = np.array(data.draw(st.lists(st.floats(0.0, 1e3), min_size=dim, max_size=dim)))
    width[0] = 0.0 if dim > 1 and seed % 3 == 0 else width[0]  # sometimes a fixed variable
    box = np.stack([lo, lo + width], axis=1)
    rec = Recorder(lambda X: (np.sin(X).sum(axis=1), np.cos(X[:, :1]) - 0.5))
    n_init = max(4, 18 * dim)
    res = lshade_cop(rec, box, max_evals=n_init + extra, seed=seed)
    X = np.vstack(rec.batches)
    assert res.nfev == rec.rows == n_init + extra
    assert np.all(X >= box[:, 0]) and np.all(X <= box[:, 1])


def test_boundary_optimum_is_found_feasible() -> None:
    res = lshade_cop(sphere_with_disc, BOX3, max_evals=6000, seed=3)
    target = 3.0 * np.array([4.0, 2.0, 1.0]) / math.sqrt(21.0)
    assert res.feasible and res.violation == 0.0
    np.testing.assert_allclose(res.x, target, atol=1e-3)
    assert res.fun == pytest.approx((math.sqrt(21.0) - 3.0) ** 2, abs=1e-5)


def test_unconstrained_problem_with_zero_constraints() -> None:
    def sphere(X):
        return (X**2).sum(axis=1), np.zeros((X.shape[0], 0))

    res = lshade_cop(sphere, [[-3, 3]] * 4, max_evals=8000, seed=0)
    assert res.feasible and res.fun < 1e-8


def test_deadline_with_fake_clock_stops_after_the_expected_generation() -> None:
    clock = FakeClock(step=1.0)
    rec = Recorder(sphere_with_disc)
    # Reads: start (t=0), after the initial population (1), after generation k (k + 1).
    res = lshade_cop(rec, BOX3, max_evals=100_000, seed=0, deadline_s=4.0, clock=clock)
    assert res.stop_reason == "deadline"
    assert res.nit == 3 and len(rec.batches) == 4
    assert res.nfev == rec.rows
    assert clock.calls == 5


def test_deadline_result_is_the_best_so_far() -> None:
    # Same seed, same generations: the deadline result equals a budget-stopped run's state.
    seen = []
    lshade_cop(
        sphere_with_disc,
        BOX3,
        max_evals=100_000,
        seed=4,
        callback=lambda s: seen.append(s) or s.nit >= 3,
    )
    res = lshade_cop(
        sphere_with_disc, BOX3, max_evals=100_000, seed=4, deadline_s=4.0, clock=FakeClock()
    )
    assert res.nit == 3
    np.testing.assert_array_equal(res.x, seen[-1].x)
    assert res.fun == seen[-1].fun and res.nfev == seen[-1].nfev


def test_deadline_already_passed_returns_the_initial_best() -> None:
    rec = Recorder(sphere_with_disc)
    res = lshade_cop(rec, BOX3, max_evals=10_000, seed=0, deadline_s=0.0, clock=FakeClock())
    assert res.stop_reason == "deadline" and res.nit == 0 and len(rec.batches) == 1


def test_clock_is_not_read_without_a_deadline() -> None:
    clock = FakeClock()
    lshade_cop(sphere_with_disc, BOX3, max_evals=500, seed=0, clock=clock)
    assert clock.calls == 0


def test_callback_stops_early_and_sees_state() -> None:
    states = []

    def cb(state) -> bool:
        states.append(state)
        return state.nit == 5

    res = lshade_cop(sphere_with_disc, BOX3, max_evals=100_000, seed=0, callback=cb)
    assert res.stop_reason == "callback" and res.nit == 5
    assert [s.nit for s in states] == [1, 2, 3, 4, 5]
    assert [s.nfev for s in states] == sorted(s.nfev for s in states)
    assert states[-1].memory_f.shape == (6,)
    assert states[-1].feasible == (states[-1].violation == 0.0)
    assert states[-1].population_size <= 54


def test_warm_start_near_the_optimum_converges_faster() -> None:
    # A feasible point near g07's optimum (f about 19 above f*); at a small budget the warm start
    # ends far closer to f* than a cold start with the same seed.
    p = PROBLEMS["g07"]
    width = p.bounds[:, 1] - p.bounds[:, 0]
    X = p.x_star + np.random.default_rng(0).normal(scale=0.02, size=(5000, p.dim)) * width
    f, g = p(X)
    near = X[np.flatnonzero(g.max(axis=1) <= 0)[0]]
    for seed in (0, 1, 2):
        cold = lshade_cop(p, p.bounds, max_evals=3000, seed=seed)
        warm = lshade_cop(p, p.bounds, max_evals=3000, seed=seed, x0=near, init_sigma=0.01)
        assert warm.feasible
        assert warm.fun - p.f_star < 0.5 * (cold.fun - p.f_star)


def test_x0_and_init_population_seed_the_first_batch() -> None:
    rec = Recorder(sphere_with_disc)
    x0 = np.array([1.0, 1.0, 1.0])
    given = np.array([[0.5, 0.5, 0.5], [9.0, 9.0, 9.0]])  # second row is clipped into the box
    lshade_cop(rec, BOX3, max_evals=200, seed=0, x0=x0, init_population=given, init_sigma=1e-3)
    first = rec.batches[0]
    assert first.shape == (54, 3)
    np.testing.assert_array_equal(first[0], given[0])
    np.testing.assert_array_equal(first[1], [5.0, 3.0, 9.0])
    np.testing.assert_array_equal(first[2], x0)
    near = np.all(np.abs(first - x0) <= 0.05, axis=1)
    assert near.sum() == math.ceil(X0_FRACTION * 52)


def test_large_init_population_overrides_the_population_size() -> None:
    rec = Recorder(sphere_with_disc)
    P = np.random.default_rng(0).uniform(BOX3[:, 0], BOX3[:, 1], size=(70, 3))
    lshade_cop(rec, BOX3, max_evals=500, seed=0, init_population=P)
    np.testing.assert_array_equal(rec.batches[0], P)


def test_nan_outputs_count_as_infinitely_infeasible() -> None:
    def fun(X):
        f, g = sphere_with_disc(X)
        bad = X[:, 0] > 0
        f = np.where(bad, np.nan, f)
        return f, g

    res = lshade_cop(fun, BOX3, max_evals=3000, seed=0)
    assert res.feasible and res.x[0] <= 0 and math.isfinite(res.fun)

    def all_nan(X):
        return np.full(X.shape[0], np.nan), np.full((X.shape[0], 1), np.nan)

    res = lshade_cop(all_nan, BOX3, max_evals=200, seed=0)
    assert not res.feasible and res.violation == math.inf


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"bounds": [[1.0, 0.0]]}, "bounds"),
        ({"bounds": [[0.0, np.inf]]}, "bounds"),
        ({"bounds": [[0.0, np.nan]]}, "bounds"),
        ({"bounds": [0.0, 1.0]}, "bounds"),
        ({"bounds": np.zeros((2, 3))}, "bounds"),
        ({"max_evals": 53}, "max_evals"),
        ({"max_evals": 100.0}, "max_evals"),
        ({"x0": [0.0, 0.0]}, "x0"),
        ({"x0": [0.0, np.nan, 0.0]}, "x0"),
        ({"init_population": np.zeros((3, 2))}, "init_population"),
        ({"init_sigma": -1.0}, "init_sigma"),
        ({"seed": "abc"}, "seed"),
        ({"deadline_s": -1.0}, "deadline_s"),
        ({"pop_min": 2}, "pop_min"),
        ({"p_best": 0.0}, "p_best"),
        ({"memory_size": 0}, "memory_size"),
        ({"archive_rate": -1.0}, "archive_rate"),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(kwargs: dict, name: str) -> None:
    args = {"bounds": BOX3, "max_evals": 1000}
    args.update(kwargs)
    bounds = args.pop("bounds")
    with pytest.raises(ValueError, match=name):
        lshade_cop(sphere_with_disc, bounds, **args)


@pytest.mark.parametrize(
    "bad_fun",
    [
        lambda X: (np.zeros(X.shape[0] + 1), np.zeros((X.shape[0], 1))),
        lambda X: (np.zeros(X.shape[0]), np.zeros(X.shape[0])),
        lambda X: (np.zeros((X.shape[0], 1)), np.zeros((X.shape[0], 1))),
        lambda X: np.zeros(X.shape[0]),
    ],
)
def test_fun_with_wrong_output_shapes_raises_value_error(bad_fun) -> None:
    with pytest.raises(ValueError, match="fun"):
        lshade_cop(bad_fun, BOX3, max_evals=1000, seed=0)


def test_fun_changing_its_constraint_count_raises() -> None:
    calls = []

    def fun(X):
        calls.append(1)
        m = 1 if len(calls) == 1 else 2
        return np.zeros(X.shape[0]), np.zeros((X.shape[0], m))

    with pytest.raises(ValueError, match="fun"):
        lshade_cop(fun, BOX3, max_evals=1000, seed=0)


def test_solver_steps_one_generation_at_a_time() -> None:
    rec = Recorder(sphere_with_disc)
    solver = LshadeCopSolver(rec, BOX3, max_evals=400, rng=np.random.default_rng(0))
    assert solver.nfev == 54 and solver.nit == 0
    solver.step()
    assert solver.nit == 1 and solver.nfev == 108 and len(rec.batches) == 2
    while not solver.exhausted:
        solver.step()
    solver.step()  # no-op once exhausted
    assert solver.nfev == 400 == rec.rows
    assert solver.result("max_evals").nfev == 400


@pytest.mark.parametrize("name", ["g04", "g06", "g08", "g24"])
def test_solves_small_cec2006_problems_to_1e4(name: str) -> None:
    p = PROBLEMS[name]
    res = lshade_cop(p, p.bounds, max_evals=10_000, seed=0)
    assert res.feasible
    assert abs(res.fun - p.f_star) <= 1e-4 * max(1.0, abs(p.f_star))


@pytest.mark.slow
@pytest.mark.parametrize(("name", "budget"), [("g01", 30_000), ("g07", 40_000), ("g09", 30_000)])
def test_solves_larger_cec2006_problems_to_1e4(name: str, budget: int) -> None:
    p = PROBLEMS[name]
    for seed in (0, 1):
        res = lshade_cop(p, p.bounds, max_evals=budget, seed=seed)
        assert res.feasible
        assert abs(res.fun - p.f_star) <= 1e-4 * max(1.0, abs(p.f_star))


def test_compiled_trials_equal_the_array_form_bit_for_bit():
    """The member-by-member trial construction (p-best pool included) against the array form
    it replaced."""
    from companion.planning.lshade import _pick, _trials, midpoint_repair, pbest_pool

    rng = np.random.default_rng(5)
    for trial in range(300):
        n = int(rng.integers(4, 30))
        dim = int(rng.integers(1, 25))
        n_arch = int(rng.integers(0, 40)) if trial % 4 else 0
        lo = -rng.random(dim) * 5.0
        hi = rng.random(dim) * 5.0
        X = lo + rng.random((n, dim)) * (hi - lo)
        archive = lo + rng.random((n_arch, dim)) * (hi - lo)
        F = rng.random(n)
        cr = rng.random(n) * (trial % 3 != 0)
        u = rng.random((n, dim + 4))
        f = rng.integers(0, 4, n).astype(float)  # ties
        v = rng.choice([0.0, 0.0, 0.5, 1.0, np.inf], n)  # feasible, not, NaN-marked
        p_best = float(rng.uniform(0.05, 1.0))
        pool = pbest_pool(f, v, p_best)
        idx = np.arange(n)
        pb = pool[_pick(u[:, dim], pool.size)]
        r1 = _pick(u[:, dim + 1], n - 1)
        r1 += r1 >= idx
        union = np.concatenate([X, archive]) if n_arch else X
        lo_ex, hi_ex = np.minimum(idx, r1), np.maximum(idx, r1)
        r2 = _pick(u[:, dim + 2], union.shape[0] - 2)
        r2 += r2 >= lo_ex
        r2 += r2 >= hi_ex
        Fc = F[:, None]
        V = X + Fc * (X[pb] - X) + Fc * (X[r1] - union[r2])
        cross = u[:, :dim] < cr[:, None]
        cross[idx, _pick(u[:, dim + 3], dim)] = True
        expected = midpoint_repair(np.where(cross, V, X), X, lo, hi)
        A = np.vstack([archive, rng.random((int(rng.integers(0, 5)), dim))])  # spare rows
        k = max(2, int(round(p_best * n)))
        got = _trials(X, A, n_arch, F, cr, u, f, v, k, lo, hi)
        assert got.tobytes() == expected.tobytes()
