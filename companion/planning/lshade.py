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

Implementation: a generation's own work (parameters, trials, selection, memory update, population
reduction, archive trim) runs in a few numba kernels that repeat the floating-point operations of
the numpy array form in its order, so a seeded run gives the bits the array form gives; every
random draw is a call on the numpy Generator with the array form's shapes, in its order. The dot
products of the Lehmer means stay numpy's (BLAS).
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


# -- compiled generation ------------------------------------------------------------------
# A generation of 20 members cost some sixty numpy calls on arrays of a few dozen numbers, each
# a few microseconds of overhead; its own work now runs in the kernels below, about one call per
# phase. Each repeats the floating-point operations of the array form it replaces in the same
# order (so the same bits): the public functions above (``violation_of``, ``feasibility_order``,
# ``pbest_pool``, ``trial_wins``, ``midpoint_repair``) and the numpy generation kept as the
# oracle in ``tests/companion/planning/test_lshade_generation.py``, which holds the kernels and
# whole generations to it. The kernels draw no random numbers: every draw is a call on the
# solver's numpy Generator with the array form's shapes, in its order. Compiled without
# fast-math, cached beside this file.


@njit(cache=True)
def _block_sum(a, start, n):
    """numpy's pairwise summation of ``a[start:start + n]`` for n <= 128: in order below 8
    terms, else 8 interleaved accumulators combined as numpy does, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(start, start + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - n % 8:
        b = start + i
        r0 += a[b]
        r1 += a[b + 1]
        r2 += a[b + 2]
        r3 += a[b + 3]
        r4 += a[b + 4]
        r5 += a[b + 5]
        r6 += a[b + 6]
        r7 += a[b + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@njit(cache=True)
def _sum(a):
    """``a.sum()`` of a 1-D float array as numpy computes it: 0.0 plus the pairwise sum, which
    above 128 terms is (sum of the first n2) + (sum of the rest), ``n2 = n // 2`` rounded down
    to a multiple of 8, recursively (walked here with an explicit stack: numba's cache does
    not hold recursive functions)."""
    n = a.shape[0]
    if n <= 128:
        return 0.0 + _block_sum(a, 0, n)
    depth = 64
    start = np.empty(depth, dtype=np.int64)
    size = np.empty(depth, dtype=np.int64)
    phase = np.zeros(depth, dtype=np.int64)  # 0: fresh, 1: left half pending, 2: right half
    left = np.empty(depth)
    right = np.empty(depth)
    start[0], size[0], top, total = 0, n, 0, 0.0
    while top >= 0:
        m = size[top]
        if m <= 128 or phase[top] == 2:
            r = _block_sum(a, start[top], m) if m <= 128 else left[top] + right[top]
            top -= 1
            if top < 0:
                total = r
            elif phase[top] == 1:
                left[top] = r
            else:
                right[top] = r
            continue
        n2 = m // 2
        n2 -= n2 % 8
        if phase[top] == 0:  # descend into the left half
            phase[top] = 1
            start[top + 1], size[top + 1], phase[top + 1] = start[top], n2, 0
        else:  # left half done: the right half
            phase[top] = 2
            start[top + 1], size[top + 1], phase[top + 1] = start[top] + n2, m - n2, 0
        top += 1
    return 0.0 + total


@njit(cache=True)
def _sorts_before(a, b):
    """numpy's sort order on floats: ``a < b``, with NaN after every number."""
    return a < b or (b != b and a == a)


@njit(cache=True)
def _ahead(i, j, f, v):
    """Member i strictly ahead of member j by (violation, f) in numpy's float order."""
    if _sorts_before(v[i], v[j]):
        return True
    if _sorts_before(v[j], v[i]):
        return False
    return _sorts_before(f[i], f[j])


@njit(cache=True)
def _order(f, v):
    """:func:`feasibility_order` (``np.lexsort((f, v))``): a stable bottom-up merge sort of the
    member indices by (violation, f), ties kept in index order, as lexsort's stable sorts."""
    n = f.shape[0]
    idx = np.arange(n)
    tmp = np.empty(n, dtype=np.int64)
    width = 1
    while width < n:
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i, j, k = lo, mid, lo
            while i < mid and j < hi:
                if _ahead(idx[j], idx[i], f, v):  # the right run goes first only if strictly ahead
                    tmp[k] = idx[j]
                    j += 1
                else:
                    tmp[k] = idx[i]
                    i += 1
                k += 1
            while i < mid:
                tmp[k] = idx[i]
                i += 1
                k += 1
            while j < hi:
                tmp[k] = idx[j]
                j += 1
                k += 1
        idx, tmp = tmp, idx
        width *= 2
    return idx


@njit(cache=True)
def _pool(f, v, k):
    """:func:`pbest_pool` with ``k = max(2, round(p_best N))`` given: the first ``k`` of
    :func:`_order`, at most as many as there are feasible members when there are any."""
    order = _order(f, v)
    n_feasible = 0
    for i in range(v.shape[0]):
        if v[i] == 0.0:
            n_feasible += 1
    if n_feasible > 0:
        k = min(k, n_feasible)
    return order[:k]


@njit(cache=True)
def _parameters(u, z, c, memory_f, memory_cr, sigma_f, sigma_cr):
    """:meth:`LshadeCopSolver._sample_parameters` after its first three draws (``u`` for the
    memory slots, ``z`` normal for CR, ``c`` Cauchy for F), member by member: the slot
    ``min(int(u H), H - 1)``; ``CR = min(max(M_CR + sigma_cr z, 0), 1)`` (0 for a terminal
    slot); ``F = M_F + sigma_f c`` capped at 1 (``np.minimum``'s result, NaN kept). Returns the
    rows F, CR, M_F (3, n) and how many F are <= 0 (to be redrawn, :func:`_redraw`; capping
    first changes nothing there: min(F, 1) <= 0 iff F <= 0)."""
    n = u.shape[0]
    h = memory_f.shape[0]
    P = np.empty((3, n))
    n_redo = 0
    for i in range(n):
        slot = min(int(u[i] * h), h - 1)
        m_cr = memory_cr[slot]
        if np.isnan(m_cr):
            P[1, i] = 0.0
        else:
            x = m_cr + sigma_cr * z[i]
            x = 0.0 if x <= 0.0 else x  # np.maximum(x, 0.0): 0.0 for x <= 0, NaN kept
            P[1, i] = 1.0 if x >= 1.0 else x  # np.minimum(x, 1.0)
        m_f = memory_f[slot]
        x = m_f + sigma_f * c[i]
        P[0, i] = 1.0 if x >= 1.0 else x
        P[2, i] = m_f
        if x <= 0.0:
            n_redo += 1
    return P, n_redo


@njit(cache=True)
def _redraw(F, m_f, c, sigma_f):
    """One round of F's redraw, in place: the j-th member (in index order) with F <= 0 gets
    ``m_f + sigma_f c[j]``, capped at 1. Those members are the array form's ``redo`` (first
    ``flatnonzero(F <= 0)``, then ``redo[F[redo] <= 0]``: every other F is > 0 or NaN and is
    never redrawn). Returns how many are still <= 0."""
    j = 0
    still = 0
    for i in range(F.shape[0]):
        if F[i] <= 0.0:
            x = m_f[i] + sigma_f * c[j]
            j += 1
            F[i] = 1.0 if x >= 1.0 else x
            if x <= 0.0:
                still += 1
    return still


@njit(cache=True)
def _trials(X, A, n_arch, F, cr, u, f, v, k, lo, hi):
    """:meth:`LshadeCopSolver._mutants` after its draw ``u``, member by member: the p-best pool
    (:func:`_pool`), then for member i the p-best ``pool[pick(u[i, D])]``, r1 != i from the
    population, r2 != i, r1 from the union of the population and the archive rows
    ``A[:n_arch]`` (rows ``N..`` of the union), the mutant ``x + F (x_pb - x) + F (x_r1 -
    x~_r2)`` where ``u[i, j] < CR`` or j is the forced index, then :func:`midpoint_repair`."""
    n, dim = X.shape
    pool = _pool(f, v, k)
    n_pool = pool.shape[0]
    n_union = n + n_arch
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
            v_ij = x
            if u[i, j] < cr[i] or j == j_rand:
                x2 = X[r2, j] if r2 < n else A[r2 - n, j]
                v_ij = x + Fi * (X[pb, j] - x) + Fi * (X[r1, j] - x2)
            if v_ij < lo[j]:
                v_ij = 0.5 * (lo[j] + x)
            if v_ij > hi[j]:
                v_ij = 0.5 * (hi[j] + x)
            U[i, j] = v_ij
    return U


@njit(cache=True)
def _violation(f, g):
    """``violation_of`` of ``g (n, m)`` with m < 8 (numpy then sums a row in order from 0.0),
    and the rows with a NaN in g or a non-finite f marked: violation and f set to +inf (f in
    place), as :meth:`LshadeCopSolver._evaluate`'s array form."""
    n, m = g.shape
    v = np.empty(n)
    for i in range(n):
        bad = not np.isfinite(f[i])
        total = 0.0
        for j in range(m):
            x = g[i, j]
            if np.isnan(x):
                bad = True
            else:
                total += x if x > 0.0 else 0.0  # np.maximum(x, 0.0)
        if bad:
            v[i] = np.inf
            f[i] = np.inf
        else:
            v[i] = total
    return v


@njit(cache=True)
def _select(X, f, v, U, f_t, v_t, which, F, cr, A, n_arch, S):
    """Deb's-rules selection, member by member, in place: trial k (member ``which[k]``)
    replaces its parent when it wins (:func:`trial_wins`); when it is strictly better, its F,
    CR and improvement (the drop in violation if it violates less, else in f) go to column
    ``n_s`` of ``S``'s rows 0, 1, 2 and the parent to the archive row ``A[n_arch + n_s]``.
    Returns the number ``n_s`` of strict successes."""
    n_s = 0
    for k in range(which.shape[0]):
        i = which[k]
        ft, vt, fp, vp = f_t[k], v_t[k], f[i], v[i]
        if vt < vp or (vt == vp and ft < fp):
            S[0, n_s] = F[i]
            S[1, n_s] = cr[i]
            S[2, n_s] = vp - vt if vt < vp else fp - ft
            A[n_arch + n_s, :] = X[i, :]
            n_s += 1
        if vt < vp or (vt == vp and ft <= fp):
            X[i, :] = U[i, :]
            f[i] = ft
            v[i] = vt
    return n_s


@njit(cache=True)
def _lehmer_terms(S, n):
    """The success-history update's weights and sums from ``n >= 1`` successes (F, CR and
    improvement in ``S[0:3, :n]``): the weights ``w`` (equal shares of the infinite
    improvements if any, else ``delta / sum(delta)``, or equal shares when that sum is <= 0),
    ``w F`` and ``w CR`` into ``S[3, :n]`` and ``S[4, :n]``; returns their numpy sums and
    ``max(CR)`` (NaN kept). A weighted Lehmer mean is then ``(w s) @ s / sum(w s)``."""
    n_inf = 0
    for j in range(n):
        if not np.isfinite(S[2, j]):
            n_inf += 1
    total = 0.0 if n_inf > 0 else _sum(S[2, :n])
    top = S[1, 0]
    for j in range(n):
        if n_inf > 0:
            w = (0.0 if np.isfinite(S[2, j]) else 1.0) / n_inf
        else:
            w = 1.0 / n if total <= 0.0 else S[2, j] / total
        S[3, j] = w * S[0, j]
        S[4, j] = w * S[1, j]
        if S[1, j] > top or np.isnan(S[1, j]):
            top = S[1, j]
    return _sum(S[3, :n]), _sum(S[4, :n]), top


@njit(cache=True)
def _shrink(X, f, v, target):
    """Keep the best ``target`` members by :func:`_order`, in index order, in the first rows
    of X, f, v (in place; the array form is ``keep = sort(order[:target])``, ``X[keep]``)."""
    n = f.shape[0]
    order = _order(f, v)
    kept = np.zeros(n, dtype=np.bool_)
    for j in range(target):
        kept[order[j]] = True
    w = 0
    for i in range(n):
        if kept[i]:
            if w != i:
                X[w, :] = X[i, :]
                f[w] = f[i]
                v[w] = v[i]
            w += 1


@njit(cache=True)
def _generation_end(X, f, v, U, f_t, v_t, which, F, cr, A, n_arch, S, target):
    """A generation after its evaluation, in one call: :func:`_select`, then with any strict
    success :func:`_lehmer_terms`, then :func:`_shrink` when ``target`` is below the
    population size. Returns ``n_s`` and the sums and max of :func:`_lehmer_terms` (0 when
    ``n_s`` is 0)."""
    n_s = _select(X, f, v, U, f_t, v_t, which, F, cr, A, n_arch, S)
    sum_f, sum_cr, max_cr = 0.0, 0.0, 0.0
    if n_s > 0:
        sum_f, sum_cr, max_cr = _lehmer_terms(S, n_s)
    if target < f.shape[0]:
        _shrink(X, f, v, target)
    return n_s, sum_f, sum_cr, max_cr


@njit(cache=True)
def _trim(A, n_arch, keys, cap):
    """The archive's random subset, in place: rows ``argsort(keys)[:cap]`` of ``A[:n_arch]``,
    in that order, to the first ``cap`` rows. With distinct keys the sorted order is unique;
    when two keys tie, returns False and leaves ``A`` alone (numpy's argsort then decides)."""
    order = _order(keys, np.zeros(n_arch))
    for j in range(1, n_arch):
        if keys[order[j]] == keys[order[j - 1]]:
            return False
    kept = np.empty((cap, A.shape[1]))
    for j in range(cap):
        kept[j, :] = A[order[j], :]
    A[:cap, :] = kept
    return True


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
        # contiguous copies: a column of the bounds is a strided view except for one
        # variable, and the compiled trials would need a second signature for that case
        self.lo = np.ascontiguousarray(self.bounds[:, 0])
        self.hi = np.ascontiguousarray(self.bounds[:, 1])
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
        # The archive's rows live in a buffer with room for a generation's additions; the
        # successes of a generation in another (:func:`_select`, :func:`_lehmer_terms`).
        capacity = int(round(self.archive_rate * self.pop_init)) + self.pop_init
        self._archive = np.empty((capacity, dim))
        self._n_archive = 0
        self._success = np.empty((5, self.pop_init))  # F, CR, improvement, w F, w CR
        self._members = np.arange(self.pop_init)
        self.memory_f = np.full(int(memory_size), 0.5)
        self.memory_cr = np.full(int(memory_size), 0.5)  # NaN marks the terminal value
        self._k = 0

    @property
    def archive(self) -> np.ndarray:
        """The archived parents (k, D), oldest first until the archive is first trimmed."""
        return self._archive[: self._n_archive]

    @archive.setter
    def archive(self, rows: object) -> None:
        rows = np.asarray(rows, dtype=float).reshape(-1, self.bounds.shape[0])
        need = rows.shape[0] + max(self.X.shape[0], self.pop_init)
        if self._archive.shape[0] < need:
            self._archive = np.empty((need, self.bounds.shape[0]))
        self._archive[: rows.shape[0]] = rows
        self._n_archive = rows.shape[0]

    def _reserve(self, n: int) -> None:
        """Room for the successes of a generation of ``n`` members and their archived
        parents (the buffers only grow if the state was set from outside)."""
        if self._success.shape[1] < n:
            self._success = np.empty((5, n))
        if self._archive.shape[0] < self._n_archive + n:
            grown = np.empty((self._n_archive + n, self._archive.shape[1]))
            grown[: self._n_archive] = self.archive
            self._archive = grown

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
        g = np.asarray(g_raw, dtype=float)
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
        if g.shape[1] < 8:  # compiled: the same sums (numpy adds fewer than 8 terms in order)
            return f, _violation(f, g)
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
        """F (n,) and CR (n,) drawn around randomly chosen memory slots (:func:`_parameters`;
        F redrawn from its slot's Cauchy while <= 0, :func:`_redraw`)."""
        rng = self.rng
        u = rng.random(n)
        z = rng.standard_normal(n)
        c = rng.standard_cauchy(n)
        P, n_redo = _parameters(u, z, c, self.memory_f, self.memory_cr, _SIGMA_F, _SIGMA_CR)
        F, cr, m_f = P
        while n_redo:
            n_redo = _redraw(F, m_f, rng.standard_cauchy(n_redo), _SIGMA_F)
        return F, cr

    def _mutants(self, F: np.ndarray, cr: np.ndarray) -> np.ndarray:
        """Trial vectors (n, D): current-to-pbest/1 with archive, binomial crossover, repair
        (:func:`_trials`)."""
        X = self.X
        n, dim = X.shape
        u = self.rng.random((n, dim + 4))  # crossover draws, then p-best, r1, r2, j_rand
        k = max(2, int(round(self.p_best * n)))
        A, n_arch = self._archive, self._n_archive
        return _trials(X, A, n_arch, F, cr, u, self.f, self.v, k, self.lo, self.hi)

    def step(self) -> None:
        """Advance one generation (no-op once the budget is spent): parameters, trials, their
        evaluation, then selection, memory update and population reduction
        (:func:`_generation_end`), and the archive's trim."""
        if self.exhausted:
            return
        rng = self.rng
        n = self.X.shape[0]
        F, cr = self._sample_parameters(n)
        U = self._mutants(F, cr)
        remaining = self.max_evals - self.nfev
        if remaining >= n:
            which = self._members[:n] if n <= self.pop_init else np.arange(n)
            f_t, v_t = self._evaluate(U)
        else:
            which = np.sort(rng.permutation(n)[:remaining])
            f_t, v_t = self._evaluate(U[which])
        self.nfev += which.size
        self.nit += 1
        target = self._target_size()
        self._reserve(n)
        n_s, sum_f, sum_cr, max_cr = _generation_end(
            self.X, self.f, self.v, U, f_t, v_t, which, F, cr,
            self._archive, self._n_archive, self._success, target,
        )  # fmt: skip
        if n_s:
            self._remember(n_s, sum_f, sum_cr, max_cr)
            self._n_archive += n_s
        if target < n:
            self.X, self.f, self.v = self.X[:target], self.f[:target], self.v[:target]
        self._trim_archive()

    def _remember(self, n_s: int, sum_f: float, sum_cr: float, max_cr: float) -> None:
        """Memory slot ``k`` (round robin) from the ``n_s`` successes in ``self._success`` and
        :func:`_lehmer_terms`' sums: the weighted Lehmer means of F and CR; CR's slot turns
        terminal (NaN) and stays so once every successful CR is 0."""
        S = self._success
        k = self._k
        # ``a.dot(b)`` of two vectors is numpy's BLAS dot, as ``a @ b`` (the same call, less
        # dispatch); the dot stays numpy's, its summation order being the BLAS kernel's.
        self.memory_f[k] = float(S[3, :n_s].dot(S[0, :n_s]) / sum_f)
        if math.isnan(self.memory_cr[k]) or max_cr == 0.0:
            self.memory_cr[k] = np.nan
        else:
            self.memory_cr[k] = float(S[4, :n_s].dot(S[1, :n_s]) / sum_cr)
        self._k = (k + 1) % self.memory_f.size

    def _update_memory(self, s_f: np.ndarray, s_cr: np.ndarray, delta: np.ndarray) -> None:
        """The memory update from given successes (F, CR, improvement; at least one), as a
        generation makes it from its selection."""
        n = len(delta)
        self._reserve(n)
        self._success[:3, :n] = s_f, s_cr, delta
        self._remember(n, *_lehmer_terms(self._success, n))

    def _target_size(self) -> int:
        """The population size for the budget spent: linear from ``N_init`` to ``pop_min``."""
        frac = self.nfev / self.max_evals
        target = int(round((self.pop_min - self.pop_init) * frac + self.pop_init))
        return max(self.pop_min, target)

    def _trim_archive(self) -> None:
        """Keep a random subset of ``round(archive_rate N)`` archived rows (:func:`_trim`)."""
        cap = int(round(self.archive_rate * self.X.shape[0]))
        if self._n_archive > cap:
            keys = self.rng.random(self._n_archive)
            if not _trim(self._archive, self._n_archive, keys, cap):  # tied keys
                self._archive[:cap] = self.archive[np.argsort(keys)[:cap]]
            self._n_archive = cap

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
