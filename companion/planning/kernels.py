"""Compiled kernels of the planner's inner loop (numba): one call per candidate population.

Input: the arrays :class:`companion.planning.problem.CurveProblem` holds (base control points
and weights, which are free, the end handles, the banded sampled basis, the sample index sets,
the intruders) and a population X (N, D). Output of :func:`evaluate_population`: per candidate
the cost f, the aggregated curvature and traffic violations, the polyline length and the
geometry samples (points, for the no-fly distance, which stays in numpy: ``mission.zones``).
State: none. The same maths as the numpy terms of ``problem`` (``CurveProblem.evaluate_numpy``,
kept as the reference the tests hold this kernel to), fused so that a population of 20 costs
a few compiled passes over its samples instead of some forty numpy calls on small arrays, and
with the basis used as the band it is (degree + 1 non-zero functions at a sample, not all n).
The passes over the samples (the basis sums, the curvature, its fold) are written branch-free
over contiguous rows so that the compiler vectorises them (SIMD without fast-math: each lane
does the scalar operations, in the scalar order).

Floating point: the operations are those of the numpy terms but not always in the same order
(the basis sums run over the band, the numpy GEMM over every column), so the results agree to
rounding, not bit for bit. Runs repeat exactly: the code is compiled without fast-math (no
reassociation, no fused multiply-add) and runs on one thread; the vectorised passes give the
bits of the plain loop they replaced (``tests/companion/planning/test_bit_identity.py`` holds
:func:`evaluate_population` to that loop byte for byte). The compiled code is cached beside
this file (``cache=True``; numba falls back to a per-user cache directory where that is not
writable).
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
def _basis_sums(H, first, band, A):
    """The nine homogeneous sums at every sample: ``A[3 k + c, i, j]`` = the sum over b =
    0..width-1, in that order and from 0.0, of ``band[k, j, b] * H[c, i, first[j] + b]``
    (k: order of derivative, c: x, y, w; H (3, N, n), A (9, N, m)).

    The samples come in runs of one span (the same ``first``): along a run the control
    points are fixed, so the loop over the run's samples (with the band transposed to
    (3, width, m), contiguous in the samples) is one the compiler vectorises; width 4 (cubic)
    written out, any other width the same sums in a loop."""
    m = band.shape[1]
    N = H.shape[1]
    width = band.shape[2]
    bt = np.empty((3, width, m))
    for k in range(3):
        src = band[k]
        if width == 4:
            d0 = bt[k, 0]
            d1 = bt[k, 1]
            d2 = bt[k, 2]
            d3 = bt[k, 3]
            for j in range(m):
                d0[j] = src[j, 0]
                d1[j] = src[j, 1]
                d2[j] = src[j, 2]
                d3[j] = src[j, 3]
        else:
            for j in range(m):
                for b in range(width):
                    bt[k, b, j] = src[j, b]
    j0 = 0
    while j0 < m:
        f0 = first[j0]
        j1 = j0 + 1
        while j1 < m and first[j1] == f0:
            j1 += 1
        L = j1 - j0
        for k in range(3):
            if width == 4:
                u0 = bt[k, 0, j0:j1]
                u1 = bt[k, 1, j0:j1]
                u2 = bt[k, 2, j0:j1]
                u3 = bt[k, 3, j0:j1]
                for i in range(N):
                    x0 = H[0, i, f0]
                    x1 = H[0, i, f0 + 1]
                    x2 = H[0, i, f0 + 2]
                    x3 = H[0, i, f0 + 3]
                    y0 = H[1, i, f0]
                    y1 = H[1, i, f0 + 1]
                    y2 = H[1, i, f0 + 2]
                    y3 = H[1, i, f0 + 3]
                    w0 = H[2, i, f0]
                    w1 = H[2, i, f0 + 1]
                    w2 = H[2, i, f0 + 2]
                    w3 = H[2, i, f0 + 3]
                    ox = A[3 * k, i, j0:j1]
                    oy = A[3 * k + 1, i, j0:j1]
                    ow = A[3 * k + 2, i, j0:j1]
                    for q in range(L):
                        b0 = u0[q]
                        b1 = u1[q]
                        b2 = u2[q]
                        b3 = u3[q]
                        ox[q] = 0.0 + b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3
                        oy[q] = 0.0 + b0 * y0 + b1 * y1 + b2 * y2 + b3 * y3
                        ow[q] = 0.0 + b0 * w0 + b1 * w1 + b2 * w2 + b3 * w3
            else:
                for c in range(3):
                    for i in range(N):
                        out = A[3 * k + c, i, j0:j1]
                        for q in range(L):
                            s = 0.0
                            for b in range(width):
                                s += bt[k, b, j0 + q] * H[c, i, f0 + b]
                            out[q] = s
        j0 = j1
    return A


@njit(cache=True, error_model="numpy")
def _kappa_values(A, inv_plan, v, P):
    """From the sums A (9, L) (L = N m, candidate-major): the curvature violations v (L,) =
    100 (kappa / kappa_plan - 1) and the points and first derivatives P (4, L) (x, y, dx,
    dy), in one branch-free loop that the compiler vectorises.

    Compiled with numpy's error model (no check per division, IEEE results) so that the
    loop vectorises. A cusp (speed 0) violates by +inf; a zero weight sum gives NaN points,
    which the constraints count as violated. (Under numba's default, Python, error model
    both raised ZeroDivisionError, and the flight lost that replan.)"""
    L = v.shape[0]
    for q in range(L):
        a2 = A[2, q]
        inv = 1.0 / a2
        r1 = A[5, q] * inv
        r2 = A[8, q] * inv
        cx = A[0, q] * inv
        cy = A[1, q] * inv
        d1x = A[3, q] * inv - r1 * cx
        d1y = A[4, q] * inv - r1 * cy
        d2x = A[6, q] * inv - 2.0 * r1 * d1x - r2 * cx
        d2y = A[7, q] * inv - 2.0 * r1 * d1y - r2 * cy
        speed2 = d1x * d1x + d1y * d1y
        kap = abs(d1x * d2y - d1y * d2x) / (speed2 * math.sqrt(speed2))
        kappa = kap if speed2 != 0.0 else np.inf  # a cusp violates any bound
        v[q] = 100.0 * (kappa * inv_plan - 1.0)
        P[0, q] = cx
        P[1, q] = cy
        P[2, q] = d1x
        P[3, q] = d1y


@njit(cache=True)
def _fold_rows(v, out):
    """:func:`_fold` and :func:`_finish` of every row of v (N, m) into out (N,), branch-free:
    a positive adds to the sum (which holds +0.0 or more, so that adding 0.0 otherwise keeps
    its bits), a larger value replaces the max, a NaN only sets the flag."""
    N, m = v.shape
    i = 0
    while i + 4 <= N:  # four rows side by side (independent chains)
        t0 = t1 = t2 = t3 = 0.0
        m0 = m1 = m2 = m3 = -np.inf
        n0 = n1 = n2 = n3 = False
        for j in range(m):
            x0 = v[i, j]
            x1 = v[i + 1, j]
            x2 = v[i + 2, j]
            x3 = v[i + 3, j]
            t0 += x0 if x0 > 0.0 else 0.0
            t1 += x1 if x1 > 0.0 else 0.0
            t2 += x2 if x2 > 0.0 else 0.0
            t3 += x3 if x3 > 0.0 else 0.0
            m0 = x0 if x0 > m0 else m0
            m1 = x1 if x1 > m1 else m1
            m2 = x2 if x2 > m2 else m2
            m3 = x3 if x3 > m3 else m3
            n0 |= x0 != x0
            n1 |= x1 != x1
            n2 |= x2 != x2
            n3 |= x3 != x3
        out[i] = _finish(t0, m0, n0, m)
        out[i + 1] = _finish(t1, m1, n1, m)
        out[i + 2] = _finish(t2, m2, n2, m)
        out[i + 3] = _finish(t3, m3, n3, m)
        i += 4
    while i < N:
        total = 0.0
        top = -np.inf
        nan = False
        for j in range(m):
            x = v[i, j]
            total += x if x > 0.0 else 0.0
            top = x if x > top else top
            nan |= x != x
        out[i] = _finish(total, top, nan, m)
        i += 1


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
    # decode (problem.decode): homogeneous control points H (x, y, w; N, n)
    H = np.empty((3, N, n))
    dp2 = np.zeros(N)
    for i in range(N):
        for c in range(n):
            H[0, i, c] = P0[c, 0]
            H[1, i, c] = P0[c, 1]
            H[2, i, c] = w0[c]
        for j in range(k):
            c = free_idx[j]
            dx = X[i, 2 * j]
            dy = X[i, 2 * j + 1]
            H[0, i, c] += dx
            H[1, i, c] += dy
            dp2[i] += dx * dx + dy * dy
            H[2, i, c] *= math.exp(X[i, 2 * k + j])
        col = 3 * k
        if start[0] != 0.0:
            lam = X[i, col]
            H[0, i, 1] = start[1] + (2.0 / 3.0) * lam * start[3]
            H[1, i, 1] = start[2] + (2.0 / 3.0) * lam * start[4]
            H[0, i, 2] = start[1] + lam * start[3]
            H[1, i, 2] = start[2] + lam * start[4]
            col += 1
        if goal[0] != 0.0:
            lam = X[i, col]
            H[0, i, n - 3] = goal[1] - lam * goal[3]
            H[1, i, n - 3] = goal[2] - lam * goal[4]
            H[0, i, n - 2] = goal[1] - (2.0 / 3.0) * lam * goal[3]
            H[1, i, n - 2] = goal[2] - (2.0 / 3.0) * lam * goal[4]
        for c in range(n):
            H[0, i, c] *= H[2, i, c]
            H[1, i, c] *= H[2, i, c]
    # points and rational derivatives at every sample, in passes that the compiler
    # vectorises: the nine basis sums (A), the curvature violations (v) with the points and
    # tangents (P), the fold of v into the aggregate; points and tangents kept at the
    # geometry samples
    A = np.empty((9, N, m))
    _basis_sums(H, first, band, A)
    v = np.empty((N, m))
    P = np.empty((4, N, m))
    _kappa_values(A.reshape(9, N * m), inv_plan, v.reshape(N * m), P.reshape(4, N * m))
    _fold_rows(v, gk_out)
    for i in range(N):
        for g in range(G):
            j = geo_idx[g]
            if is_geo[j] != g:  # a sample listed twice fills its last position only
                continue
            pts_geo[i, g, 0] = P[0, i, j]
            pts_geo[i, g, 1] = P[1, i, j]
            d1_geo[i, g, 0] = P[2, i, j]
            d1_geo[i, g, 1] = P[3, i, j]
    for i in range(N):
        pg = pts_geo[i]
        for g in range(1, G):  # the chord lengths (vectorised), then their running sum
            dx = pg[g, 0] - pg[g - 1, 0]
            dy = pg[g, 1] - pg[g - 1, 1]
            arc[g] = math.sqrt(dx * dx + dy * dy)
        arc[0] = 0.0
        for g in range(1, G):
            arc[g] = arc[g - 1] + arc[g]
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
