"""Compiled kernels of the planner's inner loop (numba): one pass per candidate population.

Input: the arrays :class:`companion.planning.problem.CurveProblem` holds (base control points
and weights, which are free, the end handles, the banded sampled basis, the sample index sets,
the intruders) and a population X (N, D). Output of :func:`evaluate_population`: per candidate
the cost f, the aggregated curvature and traffic violations, the polyline length and the
geometry samples (points, for the no-fly distance, which stays in numpy: ``mission.zones``).
State: none. The same maths as the numpy terms of ``problem`` (``CurveProblem.evaluate_numpy``,
kept as the reference the tests hold this kernel to), fused so that a population of 20 costs
one pass over its samples instead of some forty numpy calls on small arrays, and with the
basis used as the band it is (degree + 1 non-zero functions at a sample, not all n).

Floating point: the operations are those of the numpy terms but not always in the same order
(the basis sums run over the band, the numpy GEMM over every column), so the results agree to
rounding, not bit for bit. Runs repeat exactly: the code is compiled without fast-math and
runs on one thread. The compiled code is cached beside this file (``cache=True``; numba falls
back to a per-user cache directory where that is not writable).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "basis_band",
    "evaluate_population",
    "aggregate_rows",
    "np_maximum",
    "np_clip_array",
    "np_clip_scalar",
]


# numpy's elementwise semantics for one float (NaN and -0.0 as numpy treats them), for
# kernels that repeat a numpy form bit for bit


@njit(cache=True)
def np_maximum(x: float, lo: float) -> float:
    """``np.maximum(x, lo)`` of floats (a NaN x passes through)."""
    return x if (x >= lo or x != x) else lo


@njit(cache=True)
def np_clip_array(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` of floats with array bounds: (x > lo ? x : lo), then (< hi ? :
    hi), a NaN x passing through (-0.0 against lo = 0.0 gives 0.0)."""
    if x != x:
        return x
    y = x if x > lo else lo
    return y if y < hi else hi


@njit(cache=True)
def np_clip_scalar(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` of floats with scalar bounds: (x < lo ? lo : x), then (> hi ?
    hi :), a NaN x passing through (-0.0 against lo = 0.0 stays -0.0)."""
    if x != x:
        return x
    y = lo if x < lo else x
    return hi if y > hi else y


@njit(cache=True)
def basis_band(degree, knots, s, max_order):
    """B-spline basis values and derivatives at samples, as a band: (first (m,) int64, values
    (max_order + 1, m, degree + 1)); ``values[k, j, r]`` is the k-th derivative of
    N_{first[j] + r, degree} at ``s[j]``, every other basis function being 0 there.

    ``knots`` clamped and validated, ``s`` in [knots[0], knots[-1]]. The span of a sample is
    the knot interval [u_mu, u_mu+1) holding it (right-continuous, as scipy's BSpline; the end
    of the domain belongs to the last non-empty span). Cox-de Boor on the span, degree by
    degree; a derivative of order k of a degree-d function is d times the difference of the
    order k - 1 derivatives of its two degree d - 1 neighbours, each over its knot width
    (a zero width drops its term).
    """
    p = degree
    n = knots.shape[0] - p - 1
    m = s.shape[0]
    first = np.empty(m, dtype=np.int64)
    values = np.zeros((max_order + 1, m, p + 1))
    # D[k, d, r]: k-th derivative of N_{mu - d + r, d}, r = 0..d (one spare column of zeros)
    D = np.zeros((max_order + 1, p + 1, p + 2))
    for j in range(m):
        x = s[j]
        mu = np.searchsorted(knots, x, side="right") - 1
        mu = min(max(mu, p), n - 1)
        D[:] = 0.0
        D[0, 0, 0] = 1.0
        for k in range(max_order + 1):  # values (k = 0) degree by degree, then derivatives
            src = max(k - 1, 0)
            for d in range(max(k, 1), p + 1):
                for r in range(d + 1):
                    i = mu - d + r
                    v = 0.0
                    if r >= 1:  # N_{i, d-1}
                        den = knots[i + d] - knots[i]
                        if den > 0.0:
                            if k == 0:
                                v += (x - knots[i]) / den * D[0, d - 1, r - 1]
                            else:
                                v += D[src, d - 1, r - 1] / den
                    if r <= d - 1:  # N_{i+1, d-1}
                        den = knots[i + d + 1] - knots[i + 1]
                        if den > 0.0:
                            if k == 0:
                                v += (knots[i + d + 1] - x) / den * D[0, d - 1, r]
                            else:
                                v -= D[src, d - 1, r] / den
                    D[k, d, r] = v if k == 0 else d * v
        first[j] = mu - p
        for k in range(max_order + 1):
            for r in range(p + 1):
                values[k, j, r] = D[k, p, r]
    return first, values


@njit(cache=True)
def _fold(total: float, top: float, nan: bool, x: float) -> tuple[float, float, bool]:
    """One value into a row aggregate (sum of positives, max, NaN seen)."""
    if x != x:
        return total, top, True
    if x > 0.0:
        total += x
    if x > top:
        top = x
    return total, top, nan


@njit(cache=True)
def _finish(total: float, top: float, nan: bool, count: int) -> float:
    """``problem._aggregate`` of one row from its fold: the sum of the positive violations
    if any, else the largest margin (at most 0; -1 where nothing was checked)."""
    if count == 0:
        return -1.0
    if nan:  # an undefined value violates (a cusp, a degenerate tangent)
        return np.inf
    if total > 0.0:
        return total
    if not math.isfinite(top):
        return -1.0
    return min(top, 0.0)


@njit(cache=True)
def aggregate_rows(v: np.ndarray) -> np.ndarray:
    """``problem._aggregate`` of (N, K) violations, row by row."""
    N, K = v.shape
    out = np.empty(N)
    for i in range(N):
        total, top, nan = 0.0, -np.inf, False
        for q in range(K):
            total, top, nan = _fold(total, top, nan, v[i, q])
        out[i] = _finish(total, top, nan, K)
    return out


@njit(cache=True)
def evaluate_population(
    X,
    P0,
    w0,
    free_idx,
    start,  # (5,): has_start, s_pt (2), d_start (2)
    goal,  # (5,): has_goal, g_pt (2), d_goal (2)
    first,
    band,  # (3, m, width)
    geo_idx,
    traffic_idx,  # indices into the geometry samples checked against traffic
    intr_pos,
    intr_vel,
    intr_R,
    params,  # (9,): see CurveProblem._kernel_args
):
    """(f, g_kappa, g_traffic, length (N,), points at the geometry samples (N, G, 2))."""
    N = X.shape[0]
    n = P0.shape[0]
    k = free_idx.shape[0]
    m = band.shape[1]
    width = band.shape[2]
    G = geo_idx.shape[0]
    n_intr = intr_pos.shape[0]
    V = params[0]
    kappa_plan = params[1]
    dp_weight = params[2]
    use_vo = params[3] != 0.0
    horizon = params[4]
    remaining = params[5] != 0.0
    h_min = params[6]
    h_max = params[7]
    whole = params[8] != 0.0
    f_out = np.empty(N)
    gk_out = np.empty(N)
    gv_out = np.empty(N)
    len_out = np.empty(N)
    pts_geo = np.empty((N, G, 2))
    d1_geo = np.empty((N, G, 2))
    arc = np.empty(G)
    is_geo = np.full(m, -1, dtype=np.int64)
    for a in range(G):
        is_geo[geo_idx[a]] = a
    s_tau = V * horizon
    inv_plan = 1.0 / kappa_plan
    # decode (problem.decode): homogeneous control points (n, N), candidates along rows so
    # that the sample loop below runs over contiguous candidates
    hx = np.empty((n, N))
    hy = np.empty((n, N))
    hw = np.empty((n, N))
    dp2 = np.zeros(N)
    for i in range(N):
        for c in range(n):
            hx[c, i] = P0[c, 0]
            hy[c, i] = P0[c, 1]
            hw[c, i] = w0[c]
        for j in range(k):
            c = free_idx[j]
            dx = X[i, 2 * j]
            dy = X[i, 2 * j + 1]
            hx[c, i] += dx
            hy[c, i] += dy
            dp2[i] += dx * dx + dy * dy
            hw[c, i] *= math.exp(X[i, 2 * k + j])
        col = 3 * k
        if start[0] != 0.0:
            lam = X[i, col]
            hx[1, i] = start[1] + (2.0 / 3.0) * lam * start[3]
            hy[1, i] = start[2] + (2.0 / 3.0) * lam * start[4]
            hx[2, i] = start[1] + lam * start[3]
            hy[2, i] = start[2] + lam * start[4]
            col += 1
        if goal[0] != 0.0:
            lam = X[i, col]
            hx[n - 3, i] = goal[1] - lam * goal[3]
            hy[n - 3, i] = goal[2] - lam * goal[4]
            hx[n - 2, i] = goal[1] - (2.0 / 3.0) * lam * goal[3]
            hy[n - 2, i] = goal[2] - (2.0 / 3.0) * lam * goal[4]
        for c in range(n):
            hx[c, i] *= hw[c, i]
            hy[c, i] *= hw[c, i]
    # points and rational derivatives at every sample: curvature everywhere (folded into the
    # aggregate as it goes), points and tangents kept at the geometry samples
    acc = np.empty((9, N))
    kap = np.empty(N)
    cs = np.empty((5, N))
    tk = np.zeros(N)
    mk = np.full(N, -np.inf)
    nk = np.zeros(N, dtype=np.bool_)
    for j in range(m):
        acc[:] = 0.0
        f0 = first[j]
        for b in range(width):
            c = f0 + b
            b0 = band[0, j, b]
            b1 = band[1, j, b]
            b2 = band[2, j, b]
            for i in range(N):
                acc[0, i] += b0 * hx[c, i]
                acc[1, i] += b0 * hy[c, i]
                acc[2, i] += b0 * hw[c, i]
                acc[3, i] += b1 * hx[c, i]
                acc[4, i] += b1 * hy[c, i]
                acc[5, i] += b1 * hw[c, i]
                acc[6, i] += b2 * hx[c, i]
                acc[7, i] += b2 * hy[c, i]
                acc[8, i] += b2 * hw[c, i]
        for i in range(N):
            inv = 1.0 / acc[2, i]
            r1 = acc[5, i] * inv
            r2 = acc[8, i] * inv
            cx = acc[0, i] * inv
            cy = acc[1, i] * inv
            d1x = acc[3, i] * inv - r1 * cx
            d1y = acc[4, i] * inv - r1 * cy
            d2x = acc[6, i] * inv - 2.0 * r1 * d1x - r2 * cx
            d2y = acc[7, i] * inv - 2.0 * r1 * d1y - r2 * cy
            speed2 = d1x * d1x + d1y * d1y
            kap[i] = abs(d1x * d2y - d1y * d2x) / (speed2 * math.sqrt(speed2))
            cs[0, i] = cx
            cs[1, i] = cy
            cs[2, i] = d1x
            cs[3, i] = d1y
            cs[4, i] = speed2
        for i in range(N):
            kappa = kap[i] if cs[4, i] != 0.0 else np.inf  # a cusp violates any bound
            tk[i], mk[i], nk[i] = _fold(tk[i], mk[i], nk[i], 100.0 * (kappa * inv_plan - 1.0))
        g = is_geo[j]
        if g >= 0:
            for i in range(N):
                pts_geo[i, g, 0] = cs[0, i]
                pts_geo[i, g, 1] = cs[1, i]
                d1_geo[i, g, 0] = cs[2, i]
                d1_geo[i, g, 1] = cs[3, i]
    for i in range(N):
        gk_out[i] = _finish(tk[i], mk[i], nk[i], m)
        arc[0] = 0.0
        for g in range(1, G):
            dx = pts_geo[i, g, 0] - pts_geo[i, g - 1, 0]
            dy = pts_geo[i, g, 1] - pts_geo[i, g - 1, 1]
            arc[g] = arc[g - 1] + math.sqrt(dx * dx + dy * dy)
        length = arc[G - 1]
        len_out[i] = length
        f_out[i] = length + dp_weight * math.sqrt(dp2[i])
        # traffic (problem.traffic_violation)
        tt, mt, nt = 0.0, -np.inf, False
        count = traffic_idx.shape[0] * n_intr
        for a in range(traffic_idx.shape[0]):
            g = traffic_idx[a]
            pn = pts_geo[i, g, 0]
            pe = pts_geo[i, g, 1]
            if not use_vo:
                for q in range(n_intr):
                    dn = intr_pos[q, 0] - pn
                    de = intr_pos[q, 1] - pe
                    tt, mt, nt = _fold(tt, mt, nt, intr_R[q] - math.sqrt(dn * dn + de * de))
                continue
            t = arc[g] / V
            dn1 = d1_geo[i, g, 0]
            de1 = d1_geo[i, g, 1]
            scale = V / max(math.sqrt(dn1 * dn1 + de1 * de1), 1e-12)
            checked = (whole and remaining) or arc[g] <= s_tau
            if remaining:
                h = min(max(horizon - t, h_min), h_max)
            else:
                h = horizon
            for q in range(n_intr):
                if not checked:
                    tt, mt, nt = _fold(tt, mt, nt, -np.inf)
                    continue
                ivn = intr_vel[q, 0]
                ive = intr_vel[q, 1]
                rx = intr_pos[q, 0] + t * ivn - pn
                ry = intr_pos[q, 1] + t * ive - pe
                vx = dn1 * scale - ivn
                vy = de1 * scale - ive
                vv = max(vx * vx + vy * vy, 1e-12)
                ts = (rx * vx + ry * vy) / vv
                ts = min(max(ts, 0.0), h)
                rx -= ts * vx
                ry -= ts * vy
                tt, mt, nt = _fold(tt, mt, nt, intr_R[q] - math.sqrt(rx * rx + ry * ry))
        gv_out[i] = _finish(tt, mt, nt, count) if n_intr else -1.0
    return f_out, gk_out, gv_out, len_out, pts_geo
