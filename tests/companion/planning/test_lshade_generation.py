"""The compiled LSHADE-COP generation against the array form it replaced, bit for bit.

``ArrayFormGeneration`` is the generation as it was written in numpy before the compiled kernels
(``step``, ``_sample_parameters``, ``_mutants``, ``_evaluate``, ``_update_memory``,
``_reduce_population`` and their helpers, copied unchanged but for the state they live on). From
the same random state and the same numpy Generator state, a generation of
:class:`LshadeCopSolver` must leave every array bit-identical and the Generator in the same state
(the same draws, in the same order).
"""

from __future__ import annotations

import numpy as np
import pytest

from companion.planning.lshade import (
    LshadeCopSolver,
    _order,
    _sum,
    _trim,
    feasibility_order,
    midpoint_repair,
    pbest_pool,
    trial_wins,
    violation_of,
)

_SIGMA_F = 0.1
_SIGMA_CR = 0.1


def _pick(u: np.ndarray, k: int) -> np.ndarray:
    return np.minimum((u * k).astype(np.intp), k - 1)


def _lehmer_mean(values: np.ndarray, weights: np.ndarray) -> float:
    wv = weights * values
    return float(wv @ values / wv.sum())


def _success_weights(delta: np.ndarray) -> np.ndarray:
    infinite = ~np.isfinite(delta)
    if infinite.any():
        return infinite.astype(float) / np.count_nonzero(infinite)
    total = delta.sum()
    if total <= 0.0:
        return np.full(delta.shape, 1.0 / delta.size)
    return delta / total


class ArrayFormGeneration:
    """The oracle: the numpy generation, on a plain copy of a solver's state."""

    def __init__(self, solver: LshadeCopSolver) -> None:
        self._fun = solver._fun
        self.lo, self.hi = solver.lo.copy(), solver.hi.copy()
        self.rng = np.random.Generator(np.random.PCG64())
        self.rng.bit_generator.state = solver.rng.bit_generator.state
        for name in ("p_best", "archive_rate", "pop_min", "pop_init", "max_evals"):
            setattr(self, name, getattr(solver, name))
        for name in ("nfev", "nit", "_k", "n_constraints"):
            setattr(self, name, getattr(solver, name))
        for name in ("X", "f", "v", "archive", "memory_f", "memory_cr"):
            setattr(self, name, np.array(getattr(solver, name), dtype=float))

    @property
    def exhausted(self) -> bool:
        return self.nfev >= self.max_evals

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f_raw, g_raw = self._fun(X.copy())
        f = np.array(f_raw, dtype=float)
        g = np.array(g_raw, dtype=float)
        bad = ~np.isfinite(f) | np.isnan(g).any(axis=1)
        v = violation_of(np.where(np.isnan(g), 0.0, g))
        v[bad] = np.inf
        f[bad] = np.inf
        return f, v

    def _sample_parameters(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        rng = self.rng
        slot = _pick(rng.random(n), self.memory_f.size)
        m_cr = self.memory_cr[slot]
        terminal = np.isnan(m_cr)
        cr = np.where(terminal, 0.0, m_cr) + _SIGMA_CR * rng.standard_normal(n)
        cr = np.minimum(np.maximum(cr, 0.0), 1.0)
        cr[terminal] = 0.0
        m_f = self.memory_f[slot]
        F = m_f + _SIGMA_F * rng.standard_cauchy(n)
        redo = np.flatnonzero(F <= 0.0)
        while redo.size:
            F[redo] = m_f[redo] + _SIGMA_F * rng.standard_cauchy(redo.size)
            redo = redo[F[redo] <= 0.0]
        return np.minimum(F, 1.0), cr

    def _mutants(self, F: np.ndarray, cr: np.ndarray) -> np.ndarray:
        X = self.X
        n, dim = X.shape
        u = self.rng.random((n, dim + 4))
        pool = pbest_pool(self.f, self.v, self.p_best)
        idx = np.arange(n)
        pb = pool[_pick(u[:, dim], pool.size)]
        r1 = _pick(u[:, dim + 1], n - 1)
        r1 += r1 >= idx
        union = np.concatenate([X, self.archive]) if self.archive.shape[0] else X
        lo_ex, hi_ex = np.minimum(idx, r1), np.maximum(idx, r1)
        r2 = _pick(u[:, dim + 2], union.shape[0] - 2)
        r2 += r2 >= lo_ex
        r2 += r2 >= hi_ex
        Fc = F[:, None]
        V = X + Fc * (X[pb] - X) + Fc * (X[r1] - union[r2])
        cross = u[:, :dim] < cr[:, None]
        cross[idx, _pick(u[:, dim + 3], dim)] = True
        return midpoint_repair(np.where(cross, V, X), X, self.lo, self.hi)

    def step(self) -> None:
        if self.exhausted:
            return
        rng = self.rng
        n = self.X.shape[0]
        F, cr = self._sample_parameters(n)
        U = self._mutants(F, cr)
        remaining = self.max_evals - self.nfev
        which = np.arange(n) if remaining >= n else np.sort(rng.permutation(n)[:remaining])
        f_t, v_t = self._evaluate(U[which])
        self.nfev += which.size
        self.nit += 1
        f_p, v_p = self.f[which], self.v[which]
        win = trial_wins(f_t, v_t, f_p, v_p)
        strict = (v_t < v_p) | ((v_t == v_p) & (f_t < f_p))
        if strict.any():
            with np.errstate(invalid="ignore"):
                delta = np.where(v_t < v_p, v_p - v_t, f_p - f_t)[strict]
            self._update_memory(F[which][strict], cr[which][strict], _success_weights(delta))
            self.archive = np.concatenate([self.archive, self.X[which[strict]]])
        replaced = which[win]
        self.X[replaced] = U[replaced]
        self.f[replaced] = f_t[win]
        self.v[replaced] = v_t[win]
        self._reduce_population()

    def _update_memory(self, s_f: np.ndarray, s_cr: np.ndarray, w: np.ndarray) -> None:
        k = self._k
        self.memory_f[k] = _lehmer_mean(s_f, w)
        if np.isnan(self.memory_cr[k]) or s_cr.max() == 0.0:
            self.memory_cr[k] = np.nan
        else:
            self.memory_cr[k] = _lehmer_mean(s_cr, w)
        self._k = (k + 1) % self.memory_f.size

    def _reduce_population(self) -> None:
        frac = self.nfev / self.max_evals
        target = int(round((self.pop_min - self.pop_init) * frac + self.pop_init))
        target = max(self.pop_min, target)
        if target < self.X.shape[0]:
            keep = np.sort(feasibility_order(self.f, self.v)[:target])
            self.X, self.f, self.v = self.X[keep], self.f[keep], self.v[keep]
        cap = int(round(self.archive_rate * self.X.shape[0]))
        if self.archive.shape[0] > cap:
            self.archive = self.archive[np.argsort(self.rng.random(self.archive.shape[0]))[:cap]]


def _state(s) -> tuple:
    """Everything a generation changes, as exact bytes (signed zeros and NaN payloads count)."""
    names = ("X", "f", "v", "archive", "memory_f", "memory_cr")
    arrays = [np.asarray(getattr(s, name), dtype=float) for name in names]
    exact = tuple((a.shape, np.ascontiguousarray(a).tobytes()) for a in arrays)
    return exact + (s.nfev, s.nit, s._k, str(s.rng.bit_generator.state))


def _objective(m: int, rng: np.random.Generator):
    """A deterministic ``fun`` with ties in f and violation, NaN and infinite outputs."""
    B = rng.normal(size=(16, max(m, 1)))
    c = float(rng.normal())

    def fun(X):
        d = X.shape[1]
        z = X @ B[:d]
        f = np.round(np.sin(5.0 * X).sum(axis=1) + c * (X**2).sum(axis=1), 1)
        g = np.round(np.cos(z) - 0.3, 1)[:, :m]
        f = np.where(X[:, 0] > 0.8 * X[:, -1] + 1.5, np.nan, f)
        f = np.where(z[:, 0] > 2.5, np.inf, f)
        if m:
            g = np.where(z > 3.0, np.nan, g)
            g = np.where(z < -3.0, np.inf, g)
        return f, g

    return fun


def _random_solver(rng: np.random.Generator) -> LshadeCopSolver:
    dim = int(rng.integers(1, 13))
    m = int(rng.integers(0, 11))  # fewer than 8 and at least 8 constraints (two code paths)
    n = int(rng.integers(4, 41))
    lo = -rng.random(dim) * 3.0
    hi = rng.random(dim) * 3.0
    if rng.random() < 0.2:
        hi[0] = lo[0]  # a fixed variable
    pop_init = n + int(rng.integers(0, 30))
    solver = LshadeCopSolver(
        _objective(m, rng),
        np.stack([lo, hi], axis=1),
        max_evals=10 * pop_init + 200,
        rng=np.random.default_rng(int(rng.integers(2**32))),
        pop_init_factor=pop_init / dim,
        pop_min=int(rng.integers(4, n + 1)),
        memory_size=int(rng.integers(1, 8)),
        p_best=float(rng.uniform(0.01, 1.0)),
        archive_rate=float(rng.choice([0.0, 0.7, 1.4, 2.6])),
    )
    # A random state: ties in f and violation, feasible and NaN-marked members, an archive (up
    # to over its capacity), terminal and small memories (F redrawn often), any point of the
    # budget (the population shrinks; the last generation evaluates a subset).
    solver.X = lo + rng.random((n, dim)) * (hi - lo)
    solver.f = rng.choice([-1.0, 0.0, 0.5, 2.0, 3.25], n) + rng.random(n) * (rng.random() < 0.5)
    solver.v = rng.choice([0.0, 0.0, 0.1, 0.7, np.inf], n)
    solver.f[solver.v == np.inf] = np.inf
    solver.archive = lo + rng.random((int(rng.integers(0, 3 * n + 1)), dim)) * (hi - lo)
    H = solver.memory_f.size
    solver.memory_f[:] = rng.choice([0.02, 0.3, 0.5, 0.9, 1.0], H) * rng.random(H) ** 0.2
    solver.memory_cr[:] = np.where(rng.random(H) < 0.3, np.nan, rng.random(H))
    solver._k = int(rng.integers(H))
    solver.max_evals = int(rng.integers(pop_init, 40 * pop_init))
    solver.nfev = int(rng.integers(0, solver.max_evals))
    return solver


@pytest.mark.parametrize("block", range(4))
def test_generation_equals_the_array_form_bit_for_bit(block: int) -> None:
    rng = np.random.default_rng(1000 + block)
    for _ in range(60):
        solver = _random_solver(rng)
        oracle = ArrayFormGeneration(solver)
        assert _state(solver) == _state(oracle)
        for _generation in range(4):
            solver.step()
            oracle.step()
            assert _state(solver) == _state(oracle)


def test_the_oracle_comparison_sees_a_one_ulp_change() -> None:
    # The comparison is exact: a memory one ulp off, or one extra draw, is a difference.
    solver = _random_solver(np.random.default_rng(7))
    oracle = ArrayFormGeneration(solver)
    oracle.memory_f[0] = np.nextafter(oracle.memory_f[0], 2.0)
    assert _state(solver) != _state(oracle)
    oracle = ArrayFormGeneration(solver)
    oracle.rng.random()
    assert _state(solver) != _state(oracle)


def test_compiled_order_and_sum_repeat_numpy() -> None:
    rng = np.random.default_rng(3)
    for _ in range(2000):
        n = int(rng.integers(0, 300)) if rng.random() < 0.3 else int(rng.integers(0, 30))
        f = rng.choice([-np.inf, -1.0, -0.0, 0.0, 2.0, np.inf, np.nan], n)
        v = rng.choice([0.0, -0.0, 0.5, np.inf, np.nan], n)
        assert _order(f, v).tolist() == np.lexsort((f, v)).tolist()
        a = rng.random(n) * 10.0 ** rng.integers(-12, 13, n) * rng.choice([-1.0, 1.0], n)
        assert np.float64(_sum(a)).tobytes() == a.sum().tobytes()
    a = rng.random(5000) * 10.0 ** rng.integers(-12, 13, 5000)
    assert np.float64(_sum(a)).tobytes() == a.sum().tobytes()


def test_archive_trim_keeps_the_argsort_rows_and_leaves_ties_to_numpy() -> None:
    rng = np.random.default_rng(11)
    for _ in range(300):
        n_arch, dim = int(rng.integers(1, 60)), int(rng.integers(1, 6))
        cap = int(rng.integers(0, n_arch))
        A = rng.random((n_arch + 5, dim))
        keys = rng.random(n_arch)
        expected = A[:n_arch][np.argsort(keys)[:cap]]
        assert _trim(A, n_arch, keys, cap)
        assert A[:cap].tobytes() == expected.tobytes()
    A = rng.random((8, 2))
    before = A.copy()
    keys = np.array([0.5, 0.25, 0.5, 0.75])
    assert not _trim(A, 4, keys, 2)  # tied keys: the caller falls back to numpy's argsort
    assert A.tobytes() == before.tobytes()
