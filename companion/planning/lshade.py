"""LSHADE-COP: L-SHADE (Tanabe & Fukunaga, CEC 2014) with Deb's feasibility rules.

Inputs: ``fun(X (n, D)) -> (f (n,), g (n, m))`` (``g <= 0`` feasible, ``m`` may be 0), box
``bounds (D, 2)``, an evaluation budget, a seed or ``numpy.random.Generator``, optional warm start
(``x0`` and/or ``init_population``), an optional deadline read only from the injected ``clock``.
Output: :class:`LshadeResult` with the best point found. Rate: one vectorised call of ``fun`` per
generation (the whole trial population). State: the solver's population, archive and memories,
held by :class:`LshadeCopSolver` and advanced one generation per :meth:`LshadeCopSolver.step`.

Algorithm (per generation of ``N`` members): memory slot ``r`` uniform in ``0..H-1``;
``CR ~ N(M_CR[r], 0.1)`` clipped to [0, 1] (0 when the slot holds the terminal value);
``F ~ Cauchy(M_F[r], 0.1)`` redrawn while ``<= 0``, capped at 1; current-to-pbest/1,
``v = x + F (x_pbest - x) + F (x_r1 - x~_r2)`` with ``x~_r2`` from population ∪ archive;
binomial crossover; a component outside the box is set to the midpoint between the bound and the
parent's component. Memories start at 0.5 and are updated with weighted Lehmer means of the
successful F and CR. Population size shrinks linearly from ``N_init = pop_init_factor * D`` to
``pop_min`` over the budget, keeping the best members. Archive capacity ``archive_rate * N``.

Constraint handling (Deb's rules) through the lexicographic order on (violation, f), where
``violation = sum(max(g, 0))`` (constraints are not normalised): a trial replaces its parent iff
it violates less, or violates equally and has f less or equal (so among feasible points the
better-or-equal f wins and an infeasible trial never replaces a feasible parent). p-best is drawn
from the top ``max(2, round(p_best N))`` of that order, restricted to the feasible members when
any exist. Success weights for the memories: the decrease in violation when the trial violates
less, else the decrease in f. A row of ``fun``'s output with a NaN in f or g, or a non-finite f,
counts as infeasible with infinite violation (and f = +inf).

Warm start: ``init_population`` rows (clipped into the box) come first; if there are at least
``N_init`` of them they are the whole initial population. Of the remaining slots, with ``x0``
given, one third (``X0_FRACTION``, rounded up) are ``x0`` itself and Gaussian perturbations
around it with standard deviation ``init_sigma`` (default 0.1) times each bound width, clipped
into the box; the rest are uniform in the box.

Stopping: the budget ``max_evals`` is never exceeded (the last generation evaluates a random
subset of its trials if the remainder is smaller than the population); ``deadline_s`` is checked
with ``clock`` once after the initial population and once after each generation
(``stop_reason = "deadline"``); ``callback(LshadeState) -> bool`` after each generation stops the
run when it returns true (``"callback"``); otherwise ``"max_evals"``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

X0_FRACTION = 1.0 / 3.0
DEFAULT_INIT_SIGMA = 0.1
_SIGMA_F = 0.1
_SIGMA_CR = 0.1

Objective = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class LshadeResult:
    """Best point found. ``violation`` = sum(max(g, 0)); ``feasible`` iff it is 0."""

    x: np.ndarray  # (D,)
    fun: float
    violation: float
    feasible: bool
    nfev: int
    nit: int
    stop_reason: str  # "max_evals" | "deadline" | "callback"


@dataclass(frozen=True)
class LshadeState:
    """What a callback sees after each generation (arrays are copies)."""

    nit: int
    nfev: int
    x: np.ndarray  # (D,) best so far
    fun: float
    violation: float
    feasible: bool
    population_size: int
    memory_f: np.ndarray  # (H,)
    memory_cr: np.ndarray  # (H,), NaN = terminal value


def violation_of(g: np.ndarray) -> np.ndarray:
    """Total violation ``sum(max(g, 0))`` per row of ``g (n, m)`` -> (n,)."""
    return np.maximum(g, 0.0).sum(axis=1)


def feasibility_order(f: np.ndarray, violation: np.ndarray) -> np.ndarray:
    """Indices sorting members best first by (violation, f): feasible by f, then the rest."""
    return np.lexsort((f, violation))


def trial_wins(
    f_trial: np.ndarray, v_trial: np.ndarray, f_parent: np.ndarray, v_parent: np.ndarray
) -> np.ndarray:
    """Deb's rules: does each trial replace its parent? (n,) bool."""
    return (v_trial < v_parent) | ((v_trial == v_parent) & (f_trial <= f_parent))


def pbest_pool(f: np.ndarray, violation: np.ndarray, p_best: float) -> np.ndarray:
    """Indices the p-best vector is drawn from: the top ``max(2, round(p N))`` by (violation, f),
    limited to the feasible members when there are any."""
    order = feasibility_order(f, violation)
    k = max(2, int(round(p_best * len(f))))
    n_feasible = int(np.count_nonzero(violation == 0.0))
    if n_feasible > 0:
        k = min(k, n_feasible)
    return order[:k]


def midpoint_repair(U: np.ndarray, X: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Components of ``U (n, D)`` outside ``[lo, hi]`` move to the midpoint between the violated
    bound and the parent's component in ``X (n, D)`` (which lies inside the box)."""
    U = np.where(U < lo, 0.5 * (lo + X), U)
    return np.where(U > hi, 0.5 * (hi + X), U)


def _pick(u: np.ndarray, k: int) -> np.ndarray:
    """Uniform integers in 0..k-1 from uniforms ``u`` in [0, 1)."""
    return np.minimum((u * k).astype(np.intp), k - 1)


@njit(cache=True)
def _trials(X, union, F, cr, u, pool, lo, hi):
    """:meth:`LshadeCopSolver._mutants` after its draws, member by member (compiled): for
    member i, p-best ``pool[pick(u[i, D])]``, r1 != i from the population, r2 != i, r1 from
    population and archive, the mutant ``x + F (x_pb - x) + F (x_r1 - x~_r2)`` where
    ``u[i, j] < CR`` or j is the forced index, then :func:`midpoint_repair`. The same
    floating-point operations in the same order as the array form, so the same bits."""
    n, dim = X.shape
    n_pool = pool.shape[0]
    n_union = union.shape[0]
    U = np.empty_like(X)
    for i in range(n):
        pb = pool[min(int(u[i, dim] * n_pool), n_pool - 1)]
        r1 = min(int(u[i, dim + 1] * (n - 1)), n - 2)
        if r1 >= i:
            r1 += 1
        lo_ex, hi_ex = min(i, r1), max(i, r1)
        r2 = min(int(u[i, dim + 2] * (n_union - 2)), n_union - 3)
        if r2 >= lo_ex:
            r2 += 1
        if r2 >= hi_ex:
            r2 += 1
        j_rand = min(int(u[i, dim + 3] * dim), dim - 1)
        Fi = F[i]
        for j in range(dim):
            x = X[i, j]
            v = x
            if u[i, j] < cr[i] or j == j_rand:
                v = x + Fi * (X[pb, j] - x) + Fi * (X[r1, j] - union[r2, j])
            if v < lo[j]:
                v = 0.5 * (lo[j] + x)
            if v > hi[j]:
                v = 0.5 * (hi[j] + x)
            U[i, j] = v
    return U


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


def _as_rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        return np.random.default_rng(seed)
    raise ValueError(f"seed: expected an int, None or numpy.random.Generator, got {seed!r}")


def _check_bounds(bounds: object) -> np.ndarray:
    try:
        b = np.array(bounds, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bounds: not a numeric (D, 2) array ({exc})") from None
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ValueError(f"bounds: expected shape (D, 2) with D >= 1, got {b.shape}")
    if not np.all(np.isfinite(b)):
        raise ValueError("bounds: must be finite")
    bad = np.flatnonzero(b[:, 0] > b[:, 1])
    if bad.size:
        raise ValueError(f"bounds: lo > hi for dimension(s) {bad.tolist()}")
    return b


class LshadeCopSolver:
    """The LSHADE-COP state machine: construct (evaluates the initial population), then call
    :meth:`step` until :attr:`exhausted`; :meth:`result` gives the best so far at any time."""

    def __init__(
        self,
        fun: Objective,
        bounds: object,
        *,
        max_evals: int,
        rng: np.random.Generator,
        x0: object = None,
        init_population: object = None,
        init_sigma: float | None = None,
        pop_init_factor: float = 18,
        pop_min: int = 4,
        memory_size: int = 6,
        p_best: float = 0.11,
        archive_rate: float = 2.6,
    ) -> None:
        self._fun = fun
        self.bounds = _check_bounds(bounds)
        self.lo, self.hi = self.bounds[:, 0], self.bounds[:, 1]
        dim = self.bounds.shape[0]
        if not isinstance(pop_min, int | np.integer) or pop_min < 4:
            raise ValueError(f"pop_min: expected an int >= 4, got {pop_min!r}")
        if not (isinstance(memory_size, int | np.integer) and memory_size >= 1):
            raise ValueError(f"memory_size: expected an int >= 1, got {memory_size!r}")
        if not (math.isfinite(pop_init_factor) and pop_init_factor > 0):
            raise ValueError(f"pop_init_factor: expected a positive number, got {pop_init_factor}")
        if not (0.0 < p_best <= 1.0):
            raise ValueError(f"p_best: expected 0 < p_best <= 1, got {p_best}")
        if not (math.isfinite(archive_rate) and archive_rate >= 0):
            raise ValueError(f"archive_rate: expected a finite number >= 0, got {archive_rate}")
        sigma = DEFAULT_INIT_SIGMA if init_sigma is None else float(init_sigma)
        if not (math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"init_sigma: expected a positive number, got {init_sigma}")
        self.rng = rng
        self.p_best = float(p_best)
        self.archive_rate = float(archive_rate)
        self.pop_min = int(pop_min)

        X = self._initial_population(
            dim, max(self.pop_min, int(round(pop_init_factor * dim))), x0, init_population, sigma
        )
        self.pop_init = X.shape[0]
        if isinstance(max_evals, bool) or not isinstance(max_evals, int | np.integer):
            raise ValueError(f"max_evals: expected an int, got {max_evals!r}")
        if max_evals < self.pop_init:
            raise ValueError(
                f"max_evals: {max_evals} is smaller than the initial population {self.pop_init}"
            )
        self.max_evals = int(max_evals)
        self.n_constraints: int | None = None
        self.X = X
        self.f, self.v = self._evaluate(X)
        self.nfev = X.shape[0]
        self.nit = 0
        self.archive = np.empty((0, dim))
        self.memory_f = np.full(int(memory_size), 0.5)
        self.memory_cr = np.full(int(memory_size), 0.5)  # NaN marks the terminal value
        self._k = 0

    # -- set-up ---------------------------------------------------------------------------
    def _initial_population(
        self, dim: int, n_init: int, x0: object, init_population: object, sigma: float
    ) -> np.ndarray:
        rows = []
        if init_population is not None:
            P = np.array(init_population, dtype=float)
            if P.ndim != 2 or P.shape[1] != dim or P.shape[0] < 1:
                raise ValueError(f"init_population: expected shape (k, {dim}), got {P.shape}")
            if not np.all(np.isfinite(P)):
                raise ValueError("init_population: must be finite")
            rows.append(np.clip(P, self.lo, self.hi))
        n_free = max(0, n_init - sum(r.shape[0] for r in rows))
        if x0 is not None:
            c = np.array(x0, dtype=float)
            if c.shape != (dim,):
                raise ValueError(f"x0: expected shape ({dim},), got {c.shape}")
            if not np.all(np.isfinite(c)):
                raise ValueError("x0: must be finite")
            c = np.clip(c, self.lo, self.hi)
            n_x0 = min(n_free, math.ceil(X0_FRACTION * n_free))
            if n_x0 > 0:
                scale = sigma * (self.hi - self.lo)
                around = c + self.rng.standard_normal((n_x0 - 1, dim)) * scale
                rows.append(np.clip(np.vstack([c, around]), self.lo, self.hi))
                n_free -= n_x0
        if n_free > 0:
            rows.append(self.rng.uniform(self.lo, self.hi, size=(n_free, dim)))
        return np.vstack(rows)

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = X.shape[0]
        out = self._fun(X.copy())
        try:
            f_raw, g_raw = out
        except (TypeError, ValueError):
            raise ValueError("fun: must return a pair (f (n,), g (n, m))") from None
        f = np.array(f_raw, dtype=float)
        g = np.array(g_raw, dtype=float)
        if f.shape != (n,):
            raise ValueError(f"fun: f must have shape ({n},), got {f.shape}")
        if g.ndim != 2 or g.shape[0] != n:
            raise ValueError(f"fun: g must have shape ({n}, m), got {g.shape}")
        if self.n_constraints is None:
            self.n_constraints = g.shape[1]
        elif g.shape[1] != self.n_constraints:
            raise ValueError(
                f"fun: g changed from {self.n_constraints} to {g.shape[1]} constraints"
            )
        bad = ~np.isfinite(f) | np.isnan(g).any(axis=1)
        v = violation_of(np.where(np.isnan(g), 0.0, g))
        v[bad] = np.inf
        f[bad] = np.inf
        return f, v

    # -- one generation -------------------------------------------------------------------
    @property
    def exhausted(self) -> bool:
        return self.nfev >= self.max_evals

    def _sample_parameters(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """F (n,) and CR (n,) drawn around randomly chosen memory slots."""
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
        """Trial vectors (n, D): current-to-pbest/1 with archive, binomial crossover, repair."""
        X = self.X
        n, dim = X.shape
        u = self.rng.random((n, dim + 4))  # crossover draws, then p-best, r1, r2, j_rand
        pool = pbest_pool(self.f, self.v, self.p_best).astype(np.int64)
        union = np.concatenate([X, self.archive]) if self.archive.shape[0] else X
        return _trials(X, union, F, cr, u, pool, self.lo, self.hi)

    def step(self) -> None:
        """Advance one generation (no-op once the budget is spent)."""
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
            with np.errstate(invalid="ignore"):  # inf - inf where both are NaN-marked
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
        if self.archive.shape[0] > cap:  # keep a random subset
            self.archive = self.archive[np.argsort(self.rng.random(self.archive.shape[0]))[:cap]]

    # -- read-out -------------------------------------------------------------------------
    def _best(self) -> int:
        return int(feasibility_order(self.f, self.v)[0])

    def state(self) -> LshadeState:
        b = self._best()
        return LshadeState(
            nit=self.nit,
            nfev=self.nfev,
            x=self.X[b].copy(),
            fun=float(self.f[b]),
            violation=float(self.v[b]),
            feasible=bool(self.v[b] == 0.0),
            population_size=self.X.shape[0],
            memory_f=self.memory_f.copy(),
            memory_cr=self.memory_cr.copy(),
        )

    def result(self, stop_reason: str) -> LshadeResult:
        b = self._best()
        return LshadeResult(
            x=self.X[b].copy(),
            fun=float(self.f[b]),
            violation=float(self.v[b]),
            feasible=bool(self.v[b] == 0.0),
            nfev=self.nfev,
            nit=self.nit,
            stop_reason=stop_reason,
        )


def lshade_cop(
    fun: Objective,
    bounds: object,
    *,
    max_evals: int,
    seed: int | np.random.Generator | None = None,
    x0: object = None,
    init_population: object = None,
    init_sigma: float | None = None,
    deadline_s: float | None = None,
    clock: Callable[[], float] = time.perf_counter,
    pop_init_factor: float = 18,
    pop_min: int = 4,
    memory_size: int = 6,
    p_best: float = 0.11,
    archive_rate: float = 2.6,
    callback: Callable[[LshadeState], bool] | None = None,
) -> LshadeResult:
    """Minimise ``f`` subject to ``g <= 0`` in the box ``bounds (D, 2)`` (see module docstring).

    ``fun(X (n, D)) -> (f (n,), g (n, m))`` is called once per generation. Same ``seed`` (int)
    gives the identical result and ``nfev``. ``ValueError`` names the offending argument.
    """
    if deadline_s is not None and not (math.isfinite(deadline_s) and deadline_s >= 0):
        raise ValueError(f"deadline_s: expected a finite number >= 0, got {deadline_s}")
    if not callable(fun):
        raise ValueError("fun: must be callable")
    if not callable(clock):
        raise ValueError("clock: must be callable")
    if callback is not None and not callable(callback):
        raise ValueError("callback: must be callable or None")
    t0 = clock() if deadline_s is not None else 0.0
    solver = LshadeCopSolver(
        fun,
        bounds,
        max_evals=max_evals,
        rng=_as_rng(seed),
        x0=x0,
        init_population=init_population,
        init_sigma=init_sigma,
        pop_init_factor=pop_init_factor,
        pop_min=pop_min,
        memory_size=memory_size,
        p_best=p_best,
        archive_rate=archive_rate,
    )
    if deadline_s is not None and clock() - t0 >= deadline_s:
        return solver.result("deadline")
    while not solver.exhausted:
        solver.step()
        if callback is not None and callback(solver.state()):
            return solver.result("callback")
        if deadline_s is not None and clock() - t0 >= deadline_s:
            return solver.result("deadline")
    return solver.result("max_evals")
