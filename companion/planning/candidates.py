"""Warm-start candidates for one replan: smooth lateral detours and small perturbations.

Input: a :class:`~companion.planning.problem.CurveProblem` (its base curve, free control
points and bounds), the population size, the detour amplitudes (m), the perturbation scale and
a seeded ``numpy.random.Generator``. Output: the initial population (pop, D), row 0 the base
curve (Delta-chi = 0). Pure: no state, the generator is the only source of randomness.

- Detours: the free control points pushed along the base curve's normal (both sides) by a
  bump profile in arc length a from the cut, A r(a / L) r((a_end - a) / L) with
  r(x) = (1 - cos(pi clip(x, 0, 1))) / 2, which rises from 0 at the cut and is back to 0 at
  a_end, the first control point after the free ones. L is the ramp length whose curvature
  pi^2 A / (2 L^2) takes half the planning limit, capped at a_end / 2 (the amplitude then
  shrinks to what fits); each control point sits at its Greville abscissa's arc length.
  Pushing every free point by the same offset instead made kinks of 5-10 x kappa_max
  wherever the control points are close together, so no detour survived the curvature
  constraint and the search could not turn away from a head-on conflict.
- Perturbations fill the rest: Gaussian, ``init_sigma`` x the bound width, and for the
  control points at most 0.1 x the local control-polygon spacing (a 16 m move of a point 5 m
  from its neighbours is a cusp).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from companion.planning.problem import CurveProblem

__all__ = ["warm_start_population", "detour_profile"]


def detour_profile(
    arc_m: np.ndarray, end_m: float, amplitude_m: float, kappa_budget_per_m: float
) -> np.ndarray:
    """Lateral offsets (m) at arc positions ``arc_m`` (k,) of a bump that is 0 at 0 and at
    ``end_m`` and whose curvature stays within ``kappa_budget_per_m`` (module docstring)."""
    arc = np.asarray(arc_m, dtype=float)
    if end_m <= 0.0 or amplitude_m <= 0.0:
        return np.zeros_like(arc)
    return _bump(arc, end_m, *_ramp_and_amplitude(end_m, amplitude_m, kappa_budget_per_m))


def _ramp_and_amplitude(end_m: float, amplitude_m: float, kappa_budget_per_m: float):
    """The bump's ramp length L and the amplitude that fits (module docstring), as floats."""
    q = amplitude_m / (2.0 * kappa_budget_per_m)
    root = math.sqrt(q) if q >= 0.0 else float(np.sqrt(q))  # (np.sqrt's NaN below 0)
    ramp = min(math.pi * root, 0.5 * end_m)
    amp = min(amplitude_m, 2.0 * kappa_budget_per_m * ramp * ramp / math.pi**2)
    return ramp, amp


def _bump(arc: np.ndarray, end_m: float, ramp: float, amp: float) -> np.ndarray:
    up = 0.5 * (1.0 - np.cos(np.pi * np.clip(arc / ramp, 0.0, 1.0)))
    down = 0.5 * (1.0 - np.cos(np.pi * np.clip((end_m - arc) / ramp, 0.0, 1.0)))
    return amp * up * down


@njit(cache=True)
def _unit_normals(tang):
    """The left normals (-t_y, t_x) of tangents (k, >= 2), each over max(its norm, 1e-9)
    (``np.linalg.norm(axis=1)``: the square root of the squares summed from +0.0)."""
    k = tang.shape[0]
    out = np.empty((k, 2))
    for i in range(k):
        nx = -tang[i, 1]
        ny = tang[i, 0]
        q = 0.0
        q += nx * nx
        q += ny * ny
        den = math.sqrt(q)
        if not (den >= 1e-9 or den != den):  # np.maximum(den, 1e-9)
            den = 1e-9
        out[i, 0] = nx / den
        out[i, 1] = ny / den
    return out


def _control_arcs(problem: CurveProblem) -> tuple[np.ndarray, np.ndarray]:
    """Each control point's Greville abscissa xi (n,) and the base curve's arc length (m)
    from the cut at it (n,): ``(arc, xi)``."""
    U = np.asarray(problem.base.knots, dtype=float)
    p = problem.base.degree
    n = problem.n
    if 0 < p < 8:  # U[i + 1 : i + p + 1].mean() for every i at once: the same sum from +0.0
        # (numpy sums fewer than 8 values in order), over p
        acc = np.zeros(n)
        for j in range(1, p + 1):
            acc += U[j : j + n]
        xi = acc / p
    else:
        xi = np.array([U[i + 1 : i + p + 1].mean() for i in range(n)])
    return np.interp(xi, problem.s_geo, problem.base_arc_m), xi


def warm_start_population(
    problem: CurveProblem,
    *,
    pop_size: int,
    detour_offsets_m: Sequence[float],
    init_sigma: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """The initial population (max(pop_size, 1), D) for ``problem`` (module docstring)."""
    k = problem.k
    rows = [problem.x0]
    width = problem.bounds[:, 1] - problem.bounds[:, 0]
    sigma = init_sigma * width
    if k:
        idx = problem.free_idx
        a_ctrl, xi = _control_arcs(problem)
        a_free = a_ctrl[idx]
        a_end = float(a_ctrl[min(idx[-1] + 1, problem.n - 1)])
        tang = np.asarray(problem.base.derivative(xi[idx]), dtype=float)
        normal = _unit_normals(tang)
        budget = 0.5 * problem.limits.kappa_plan_per_m
        seen: set[float] = set()
        shapes: set[tuple[float, float]] = set()
        for off in detour_offsets_m:
            off = float(off)
            if a_end <= 0.0 or off <= 0.0:  # detour_profile: all zeros, key 0
                continue
            shape = _ramp_and_amplitude(a_end, off, budget)
            if shape in shapes:  # the same bump as a smaller offset's: its key is seen
                continue
            shapes.add(shape)
            prof = _bump(a_free, a_end, *shape)
            key = round(float(prof.max()), 1)  # (a top <= 0 rounds to <= 0 as with initial=0)
            if key <= 0.0 or key in seen:
                continue
            seen.add(key)
            side = (prof[:, None] * normal).reshape(-1)  # sign * prof * normal, sign = +-1
            for sign in (1.0, -1.0):
                x = problem.x0.copy()
                x[: 2 * k] = side if sign > 0.0 else -side
                rows.append(x)
        d = problem.P0[1:] - problem.P0[:-1]
        gaps = np.sqrt((d * d).sum(1))  # np.linalg.norm(np.diff(P0, axis=0), axis=1)
        local = np.minimum(gaps[idx - 1], gaps[np.minimum(idx, gaps.size - 1)])
        sigma = sigma.copy()
        sigma[: 2 * k] = np.minimum(sigma[: 2 * k], 0.1 * np.repeat(local, 2))
    size = max(pop_size, 1)
    X = np.empty((size, problem.dim))
    fixed = min(len(rows), size)
    X[:fixed] = rows[:fixed]
    if size > fixed:  # one draw of the rest: the same normals as one row at a time
        X[fixed:] = problem.x0 + sigma * rng.standard_normal((size - fixed, problem.dim))
    return np.clip(X, problem.bounds[:, 0], problem.bounds[:, 1])
