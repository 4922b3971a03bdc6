"""The compiled and Python-float fast paths around the optimiser, held bit for bit to the numpy
forms they replaced (kept here, verbatim, as the oracles).

Each test draws many random inputs (curves with repeated knots and far from the origin, tables
with coincident samples, aircraft behind the start, intruders inside the VO radius) and asserts
exact equality of every output array (``tobytes``), not closeness: a reordered sum or a fused
multiply-add in a kernel changes last bits and fails here.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import pytest
from numba import njit

from companion.planning import basis as basis_mod
from companion.planning import candidates as cand_mod
from companion.planning import nurbs as nurbs_mod
from companion.planning import problem as problem_mod
from companion.planning.basis import SampledBasis, check_knots, clamped_uniform_knots
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import (
    CurveProblem,
    Intruders,
    PlanningLimits,
    sample_parameters,
    traffic_violation,
)
from companion.planning.progress import CurveTable
from companion.planning.traffic import intruders_at_cut, traffic_ok
from companion.state import Track

LIM = PlanningLimits()


def same(a, b) -> bool:
    """Bit-identical: same type of result, shape, dtype and bytes (NaNs and signed zeros
    included)."""
    if isinstance(a, float) or isinstance(b, float):
        return type(a) is type(b) and np.float64(a).tobytes() == np.float64(b).tobytes()
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_same_sees_one_ulp_and_a_signed_zero():
    x = np.linspace(0.1, 1.0, 7)
    y = x.copy()
    y[3] = np.nextafter(y[3], 2.0)
    assert same(x, x.copy()) and not same(x, y)
    assert not same(np.array([0.0]), np.array([-0.0])) and not same(0.0, -0.0)


def test_scalar_clips_and_maxima_follow_numpys_array_loops():
    """numpy clips differently with scalar and with array bounds (which of two equal values,
    -0.0 or 0.0, comes out); the kernels' scalar forms follow each where it is used."""
    from companion.planning import kernels

    vals = [-0.0, 0.0, -1.0, 1e-300, 0.5, 1.0, 2.0, np.nan, np.inf, -np.inf]
    bounds = [(-0.0, 0.0), (0.0, 1.0), (-0.0, 1.0), (0.0, -0.0), (5.0, 15.0), (-1.0, 2.0)]
    for n in (1, 3, 20):
        for x in vals:
            arr = np.full(n, x)
            assert same(kernels.np_clip_scalar(x, 0.0, 1.0), float(np.clip(arr, 0.0, 1.0)[-1]))
            assert same(kernels.np_maximum(x, 1e-12), float(np.maximum(arr, 1e-12)[-1]))
            for lo, hi in bounds:
                scalar = float(np.clip(arr, lo, hi)[-1])
                array = float(np.clip(arr, lo, np.full(n, hi))[-1])
                assert same(kernels.np_clip_scalar(x, lo, hi), scalar), (x, lo, hi)
                assert same(kernels.np_clip_array(x, lo, hi), array), (x, lo, hi)


# ---------------------------------------------------------------------------- random inputs


def random_knots(rng, n: int, p: int) -> np.ndarray:
    inner = np.sort(rng.random(n - p - 1))
    if inner.size >= 2 and rng.random() < 0.4:  # repeated interior knots (multiplicity <= p)
        j = int(rng.integers(inner.size))
        reps = int(rng.integers(1, p + 1))
        inner[j : j + reps] = inner[j]
        inner = np.sort(inner)
    if rng.random() < 0.3:
        return clamped_uniform_knots(n, p)
    return np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])


def random_curve(rng, d: int = 2, n: int | None = None, p: int | None = None) -> NurbsCurve:
    n = int(rng.integers(4, 20)) if n is None else n
    p = int(rng.integers(1, min(5, n - 1) + 1)) if p is None else p
    offset = rng.choice([0.0, 1e3, 3e4]) * rng.normal(size=d)
    P = offset + np.cumsum(rng.normal(size=(n, d)) * rng.choice([5.0, 100.0, 400.0]), axis=0)
    if rng.random() < 0.2:
        P[0] = 0.0  # exact zeros (a waypoint at the origin)
    w = np.ones(n) if rng.random() < 0.5 else rng.uniform(0.3, 3.0, n)
    return NurbsCurve(P, w, p, random_knots(rng, n, p))


def random_table(rng) -> CurveTable:
    curve = random_curve(rng)
    if rng.random() < 0.5:
        return CurveTable.of_curve(curve, int(rng.integers(2, 300)))
    s = sample_parameters(curve.knots, int(rng.integers(1, 33)))
    pts, d1 = curve.evaluate(s), curve.derivative(s)
    if rng.random() < 0.3:  # coincident samples (zero-length segments)
        j = int(rng.integers(1, s.size))
        pts[j] = pts[j - 1]
    return CurveTable.from_samples(s, pts, d1)


def random_intruders(rng, near: np.ndarray, count: int | None = None) -> Intruders:
    count = int(rng.integers(1, 5)) if count is None else count
    pos = near + rng.normal(size=(count, 2)) * rng.choice([50.0, 500.0, 2000.0])
    vel = rng.normal(size=(count, 2)) * 25.0
    if rng.random() < 0.2:
        vel[0] = 0.0
    radius = np.where(rng.random(count) < 0.2, rng.uniform(5, 75, count), 75.0)
    return Intruders(pos, vel, radius)


# ---------------------------------------------------------------------------- progress


def project_old(table: CurveTable, pos: np.ndarray, window_m: float = 250.0) -> float:
    n = min(max(2, int(table.arc_m.searchsorted(window_m)) + 1), len(table.arc_m))
    ab = table.points_m[1:] - table.points_m[:-1]
    ab2 = (ab * ab).sum(1)
    a, ab, arc = table.points_m[: n - 1], ab[: n - 1], table.arc_m[:n]
    f = np.clip(((pos - a) * ab).sum(1) / np.maximum(ab2[: n - 1], 1e-12), 0.0, 1.0)
    d2 = ((a + f[:, None] * ab - pos) ** 2).sum(1)
    k = int(d2.argmin())
    if k == 0 and f[0] <= 0.0:
        return float(min(0.0, ((pos - a[0]) * ab[0]).sum() / max(np.linalg.norm(ab[0]), 1e-9)))
    return float(arc[k] + f[k] * (arc[k + 1] - arc[k]))


def arc_old(points_m: np.ndarray) -> np.ndarray:
    ab = points_m[1:] - points_m[:-1]
    return np.concatenate([[0.0], np.cumsum(np.sqrt((ab * ab).sum(1)))])


def after_cut_old(table: CurveTable, s_cut: float, tail: NurbsCurve):
    keep = (table.s > s_cut + 1e-12).nonzero()[0]
    s_new = np.concatenate([[0.0], (table.s.take(keep) - s_cut) / (1.0 - s_cut)])
    cp = tail.control_points[:, :2]
    pts = np.concatenate([cp[:1], table.points_m.take(keep, axis=0)])
    tan = np.concatenate([cp[1:2] - cp[:1], table.tangents.take(keep, axis=0)])
    return s_new, pts, arc_old(pts), tan


def test_projection_parameter_and_table_after_a_cut_match_the_numpy_forms():
    rng = np.random.default_rng(11)
    behind = 0
    for _ in range(600):
        tab = random_table(rng)
        assert same(tab.arc_m, arc_old(np.asarray(tab.points_m)))
        for _ in range(4):
            j = int(rng.integers(tab.s.size))
            pos = tab.points_m[j] + rng.normal(size=2) * rng.choice([0.0, 1.0, 30.0, 300.0])
            if rng.random() < 0.3:  # behind the start, along the first segment
                pos = tab.points_m[0] - rng.uniform(0, 10) * (tab.points_m[1] - tab.points_m[0])
            window = float(rng.choice([250.0, 1e-3, 1e6]))
            new, old = tab.project(pos, window), project_old(tab, pos, window)
            assert same(new, old), (new, old)
            behind += new <= 0.0
            arc = float(rng.choice([-5.0, 0.0, tab.length_m, tab.length_m + 1.0]))
            arc = arc if rng.random() < 0.3 else float(rng.uniform(0.0, tab.length_m))
            if rng.random() < 0.1:
                arc = float(tab.arc_m[int(rng.integers(tab.arc_m.size))])  # on a sample
            assert same(tab.param_at(arc), float(np.interp(arc, tab.arc_m, tab.s)))
        s_cut = float(rng.uniform(0.001, 0.999))
        if rng.random() < 0.1:
            s_cut = float(tab.s[int(rng.integers(1, tab.s.size - 1))]) if tab.s.size > 2 else 0.5
        curve = random_curve(rng)
        cut = tab.after_cut(s_cut, curve)
        for a, b in zip(
            (cut.s, cut.points_m, cut.arc_m, cut.tangents),
            after_cut_old(tab, s_cut, curve),
            strict=True,
        ):
            assert same(a, b)
    assert behind > 100  # the fallback branch (aircraft behind the start) was exercised


def test_projection_ties_take_the_first_segment_as_argmin():
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 2.0]])
    tab = CurveTable.from_samples(np.linspace(0.0, 1.0, 5), pts, np.diff(pts, axis=0, append=0))
    pos = np.array([5.0, 5.0])  # 5 m from three segments
    assert same(tab.project(pos, 1e3), project_old(tab, pos, 1e3)) and tab.project(pos, 1e3) == 5.0


def test_waypoints_reached_as_with_the_dot_product_always_computed():
    from companion.planning.initial_path import LegPlan
    from companion.planning.progress import MissionProgress
    from companion.state import Waypoint

    def update_reached_old(self, pos, flags):
        while self.next_waypoint < len(self.waypoints):
            wp = self.waypoints[self.next_waypoint]
            leg = self.legs[self.next_waypoint - 1]
            d = pos - wp.position_m
            along = float(np.dot(d, [np.cos(leg.yaw_goal_rad), np.sin(leg.yaw_goal_rad)]))
            near = np.hypot(d[0], d[1]) <= wp.acceptance_radius_m
            passed = self.leg >= self.next_waypoint and along >= 0.0
            if not (near or passed):
                return
            self.next_waypoint += 1
            flags.add("waypoint_reached")
            if self.next_waypoint >= len(self.waypoints):
                self.mission_complete = True
                flags.add("mission_complete")
                return
            if self.next_waypoint >= self.leg + 3:
                self._resync(flags)

    rng = np.random.default_rng(25)
    for _ in range(200):
        pts = np.cumsum(rng.normal(size=(int(rng.integers(2, 6)), 2)) * 300.0, axis=0)
        yaws = rng.uniform(-3, 3, len(pts))
        wps = [
            Waypoint(*p, float(y), float(rng.uniform(5, 80)))
            for p, y in zip(pts, yaws, strict=True)
        ]
        legs = []
        for i in range(len(pts) - 1):
            line = NurbsCurve(
                pts[i] + np.linspace(0, 1, 7)[:, None] * (pts[i + 1] - pts[i]), None, 3
            )
            legs.append(LegPlan(line, True, (), {}, float(yaws[i]), float(yaws[i + 1])))
        new, old = MissionProgress(wps, legs, None), MissionProgress(wps, legs, None)
        for _ in range(60):
            pos = pts[int(rng.integers(len(pts)))] + rng.normal(size=2) * rng.choice(
                [5.0, 60.0, 300.0]
            )
            leg = int(rng.integers(len(legs)))  # the cut point's leg, ahead or behind
            new.leg = old.leg = max(leg, new.leg)
            f_new: set[str] = set()
            f_old: set[str] = set()
            new.update_reached(pos, f_new)
            update_reached_old(old, pos, f_old)
            assert f_new == f_old and new.next_waypoint == old.next_waypoint
            assert new.leg == old.leg and new.mission_complete == old.mission_complete
            if new.mission_complete:
                break


# ---------------------------------------------------------------------------- nurbs


def _insert_knot_old(Pw, U, p, u, k, mult, r):
    n = len(Pw)
    if r == 0:
        return list(Pw)
    Q: list = [None] * (n + r)
    Q[: k - p + 1] = Pw[: k - p + 1]
    Q[k - mult + r :] = Pw[k - mult :]
    R = Pw[k - p : k - mult + 1]
    L = k - p
    for j in range(1, r + 1):
        L = k - p + j
        for i in range(p - j - mult + 1):
            alpha = (u - U[L + i]) / (U[i + k + 1] - U[L + i])
            beta = 1.0 - alpha
            R[i] = [alpha * b + beta * a for a, b in zip(R[i], R[i + 1], strict=True)]
        Q[L] = R[0]
        Q[k + r - j - mult] = R[p - j - mult]
    Q[L + 1 : k - mult] = R[1 : k - mult - L]
    return Q


def _half_old(Q, knots):
    w = np.array([row[-1] for row in Q], dtype=float)
    P = np.array([[x / row[-1] for x in row[:-1]] for row in Q], dtype=float)
    return P, w, np.array(knots, dtype=float), np.concatenate([P * w[:, None], w[:, None]], axis=1)


def split_old(curve: NurbsCurve, u: float):
    p = curve.degree
    U = curve.knots.tolist()
    k = bisect.bisect_right(U, u) - 1
    mult = U.count(u)
    r = max(p - mult, 0)
    Q = _insert_knot_old(curve._homogeneous.tolist(), U, p, u, k, mult, r)
    UQ = U[: k + 1] + [u] * r + U[k + 1 :]
    cut = k + r - p
    left_knots = [x / u for x in UQ[: k + r + 1] + [u]]
    right_knots = [(x - u) / (1.0 - u) for x in [u] + UQ[k - mult + 1 :]]
    right_knots[: p + 1] = [0.0] * (p + 1)
    left_knots[-p - 1 :] = [1.0] * (p + 1)
    return _half_old(Q[: cut + 1], left_knots), _half_old(Q[cut:], right_knots)


def test_split_matches_the_python_float_insertion():
    rng = np.random.default_rng(12)
    for _ in range(1500):
        curve = random_curve(rng, d=int(rng.choice([2, 3])))
        inner = curve.knots[(curve.knots > 0.0) & (curve.knots < 1.0)]
        u = float(rng.uniform(1e-6, 1.0 - 1e-6))
        if inner.size and rng.random() < 0.3:
            u = float(rng.choice(inner))  # on an existing knot (r < p)
        for piece, old in zip(curve.split(u), split_old(curve, u), strict=True):
            new = (piece.control_points, piece.weights, piece.knots, piece._homogeneous)
            assert all(same(a, b) for a, b in zip(new, old, strict=True))
            assert not any(a.flags.writeable for a in new)
            assert piece.degree == curve.degree


def check_parameters_old(s, name="s"):
    arr = np.asarray(s, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    if arr.size and (arr.min() < -1e-12 or arr.max() > 1.0 + 1e-12):
        raise ValueError(f"{name} must lie in [0, 1], got values in [{arr.min()}, {arr.max()}]")
    return np.clip(arr, 0.0, 1.0)


def rational_derivatives_old(homogeneous):
    a = homogeneous[..., :-1]
    w = homogeneous[..., -1:]
    inv_w = 1.0 / w[0]
    ders = []
    for k in range(homogeneous.shape[0]):
        v = a[k].copy()
        binom = 1.0
        for i in range(1, k + 1):
            binom = binom * (k - i + 1) / i
            v -= binom * w[i] * ders[k - i]
        ders.append(v * inv_w)
    return ders


def test_curve_evaluation_parameters_and_quotient_rule_match_the_numpy_forms():
    from scipy.interpolate import BSpline

    rng = np.random.default_rng(20)
    for _ in range(400):
        curve = random_curve(rng, d=int(rng.choice([1, 2, 3])))
        s = rng.uniform(0.0, 1.0, int(rng.integers(1, 40)))
        s[: int(rng.integers(0, 3))] = rng.choice([0.0, 1.0, -0.0, -1e-13, 1.0 + 1e-13])
        assert same(basis_mod.check_parameters(s), check_parameters_old(s))
        order = int(rng.integers(0, 4))
        spline = BSpline(curve.knots, curve._homogeneous, curve.degree, extrapolate=False)
        clipped = check_parameters_old(s)
        H = np.stack([spline(clipped, nu=k) for k in range(order + 1)])
        old = rational_derivatives_old(H)
        for a, b in zip(curve.derivatives(s, order), old, strict=True):
            assert same(a, b)
        for a, b in zip(basis_mod.rational_derivatives(H), old, strict=True):
            assert same(a, b)
    for bad in ([0.5, np.nan], [0.5, 1.0 + 1e-9], [-1e-9], [np.inf]):
        with pytest.raises(ValueError) as exc:
            basis_mod.check_parameters(np.array(bad))
        with pytest.raises(ValueError) as exc_old:
            check_parameters_old(np.array(bad))
        assert str(exc.value) == str(exc_old.value)


def sampled_evaluate_old(basis: SampledBasis, P: np.ndarray, w: np.ndarray):
    """SampledBasis.evaluate's numpy form (one GEMM, then the quotient rule in numpy)."""
    N, n, d = P.shape
    m = basis.n_samples
    first, band = basis.band
    mats = np.zeros((3, m, n))
    cols = first[:, None] + np.arange(band.shape[2])[None, :]
    np.put_along_axis(mats, np.broadcast_to(cols, (3, m, band.shape[2])), band, axis=2)
    H = np.empty((n, d + 1, N))
    wt = w.T
    np.multiply(P.transpose(1, 2, 0), wt[:, None, :], out=H[:, :d, :])
    H[:, d, :] = wt
    R = np.matmul(np.ascontiguousarray(mats.reshape(3 * m, n)), H.reshape(n, (d + 1) * N))
    R4 = R.reshape(3, m, d + 1, N)
    inv = 1.0 / R4[0, :, d:]
    r1 = R4[1, :, d:] * inv
    r2 = R4[2, :, d:] * inv
    out = np.empty((3, m, d, N))
    C, D1, D2 = out[0], out[1], out[2]
    np.multiply(R4[0, :, :d], inv, out=C)
    np.multiply(R4[1, :, :d], inv, out=D1)
    D1 -= r1 * C
    np.multiply(R4[2, :, :d], inv, out=D2)
    r1 *= 2.0
    D2 -= r1 * D1
    D2 -= r2 * C
    return mats, out.transpose(0, 3, 1, 2)


def test_sampled_basis_evaluation_matches_the_numpy_quotient_rule():
    rng = np.random.default_rng(22)
    for _ in range(300):
        curve = random_curve(rng)
        basis = SampledBasis(curve.degree, curve.knots, rng.uniform(0, 1, int(rng.integers(1, 80))))
        N, d = int(rng.integers(1, 25)), int(rng.choice([1, 2, 3]))
        P = rng.normal(size=(N, curve.n_ctrl, d)) * 500.0
        w = rng.uniform(0.3, 3.0, (N, curve.n_ctrl))
        mats, old = sampled_evaluate_old(basis, P, w)
        assert same(basis.matrices, mats)
        for a, b in zip(basis.evaluate(P, w), old, strict=True):
            assert same(a, b)


def length_old(curve: NurbsCurve, a0: float, b0: float) -> float:
    """NurbsCurve._length before (np.unique, np.split; the speed from scipy's BSpline and the
    numpy quotient rule)."""
    from scipy.interpolate import BSpline

    spline = BSpline(curve.knots, curve._homogeneous, curve.degree, extrapolate=False)
    nodes_gl, weights_gl = np.polynomial.legendre.leggauss(10)

    def gauss(a, b):
        half = 0.5 * (b - a)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * nodes_gl[None, :]
        flat = nodes.reshape(-1)
        d1 = rational_derivatives_old(np.stack([spline(flat, nu=k) for k in range(2)]))[1]
        return half * (np.linalg.norm(d1, axis=1).reshape(nodes.shape) @ weights_gl)

    inner = np.unique(curve.knots[(curve.knots > a0) & (curve.knots < b0)])
    edges = np.concatenate([[a0], inner, [b0]])
    a, b = edges[:-1], edges[1:]
    total = 0.0
    budget = None
    for _ in range(40):
        mid = 0.5 * (a + b)
        est = gauss(np.concatenate([a, a, mid]), np.concatenate([b, mid, b]))
        coarse, left, right = np.split(est, 3)
        fine = left + right
        if budget is None:
            budget = 1e-10 * float(fine.sum()) / (b0 - a0)
        ok = np.abs(fine - coarse) <= budget * (b - a)
        total += float(fine[ok].sum())
        if ok.all():
            return total
        if 2 * int((~ok).sum()) > 2048:
            return total + float(fine[~ok].sum())
        a, b, mid = a[~ok], b[~ok], mid[~ok]
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
    return total + float(gauss(a, b).sum())


def test_length_matches_the_numpy_form():
    rng = np.random.default_rng(26)
    for _ in range(150):
        curve = random_curve(rng, d=int(rng.choice([2, 3])))
        a0, b0 = 0.0, 1.0
        if rng.random() < 0.5:
            a0, b0 = sorted(float(x) for x in rng.uniform(0, 1, 2))
            if rng.random() < 0.3:
                a0 = float(rng.choice(curve.knots))  # from a knot
        assert same(curve._length(a0, b0), length_old(curve, a0, b0))


def post_init_old(P, w, degree, knots):
    """What the constructor stored before (validation by numpy, H by concatenate)."""
    P = np.array(P, dtype=float)
    w = np.ones(P.shape[0]) if w is None else np.array(w, dtype=float)
    k = clamped_uniform_knots(P.shape[0], degree) if knots is None else np.array(knots, float)
    return P, w, k, np.concatenate([P * w[:, None], w[:, None]], axis=1)


def check_knots_old(knots: object, n_ctrl: int, degree: int) -> str:
    """The error message of the numpy validation ('' when valid)."""
    k = np.array(knots, dtype=float)
    if not np.all(np.isfinite(k)):
        return "knots must be finite (found NaN or inf)"
    if np.any(np.diff(k) < 0.0):
        return "knots must be non-decreasing"
    if k[0] != 0.0 or k[-1] != 1.0:
        return f"knots must span [0, 1], got [{k[0]}, {k[-1]}]"
    if np.any(k[: degree + 1] != 0.0) or np.any(k[-degree - 1 :] != 1.0):
        return (
            f"knots must be clamped: the first and last degree + 1 = {degree + 1} knots must "
            "equal 0 and 1"
        )
    interior = k[degree + 1 : -degree - 1]
    if interior.size:
        _, counts = np.unique(interior, return_counts=True)
        if np.any(counts > degree) or np.any((interior == 0.0) | (interior == 1.0)):
            return (
                f"knots: interior knot multiplicity must be <= degree = {degree} "
                "(and interior knots strictly inside (0, 1))"
            )
    return ""


def test_constructor_stores_the_same_arrays_and_rejects_the_same_knots():
    rng = np.random.default_rng(13)
    for _ in range(400):
        curve = random_curve(rng, d=int(rng.choice([1, 2, 3])))
        for knots in (curve.knots, None):
            c = NurbsCurve(curve.control_points, curve.weights, curve.degree, knots)
            new = (c.control_points, c.weights, c.knots, c._homogeneous)
            old = post_init_old(curve.control_points, curve.weights, curve.degree, knots)
            assert all(same(a, b) for a, b in zip(new, old, strict=True))
    bad = 0
    for _ in range(3000):
        n, p = int(rng.integers(2, 9)), int(rng.integers(1, 4))
        if p >= n:
            continue
        k = random_knots(rng, n, p)
        change = int(rng.integers(6))
        j = int(rng.integers(k.size))
        if change == 1:
            k[j] = rng.choice([np.nan, np.inf, -np.inf])
        elif change == 2:
            k[j] = rng.uniform(-0.5, 1.5)
        elif change == 3:
            k[p + 1 : -p - 1] = 0.5 if k.size > 2 * p + 2 else k[p + 1 : -p - 1]
        elif change == 4:
            k[j] = rng.choice([0.0, 1.0, -0.0])
        elif change == 5:
            k = np.sort(k)
        expected = check_knots_old(k, n, p)
        bad += bool(expected)
        if expected:
            with pytest.raises(ValueError) as exc:
                check_knots(k, n, p)
            assert str(exc.value) == expected
        else:
            assert same(check_knots(k, n, p), k)
    assert bad > 500
    for w in ([1.0, np.nan, 1.0, 1.0], [1.0, 0.0, 1.0, 1.0], [1.0, -2.0, np.inf, 1.0]):
        with pytest.raises(ValueError) as exc:
            NurbsCurve(np.zeros((4, 2)), w, 3)
        wa = np.array(w)
        msg = (
            "finite" if not np.all(np.isfinite(wa)) else f"weights must be > 0, got min {wa.min()}"
        )
        assert msg in str(exc.value)
    with pytest.raises(ValueError, match="control_points must be finite"):
        NurbsCurve(np.array([[0.0, 0.0], [1.0, np.nan], [2.0, 0.0], [3.0, 0.0]]), None, 3)


def refine_old(curve: NurbsCurve, n_target: int) -> NurbsCurve:
    p = curve.degree
    U = np.asarray(curve.knots, dtype=float)
    w = np.asarray(curve.weights, dtype=float)
    H = np.hstack([np.asarray(curve.control_points, dtype=float) * w[:, None], w[:, None]])
    while H.shape[0] < n_target:
        spans = np.diff(U)
        k = int(np.argmax(spans))
        u = 0.5 * (U[k] + U[k + 1])
        Q = np.empty((H.shape[0] + 1, H.shape[1]))
        Q[: k - p + 1] = H[: k - p + 1]
        Q[k + 1 :] = H[k:]
        for i in range(k - p + 1, k + 1):
            a = (u - U[i]) / (U[i + p] - U[i])
            Q[i] = a * H[i] + (1.0 - a) * H[i - 1]
        H = Q
        U = np.concatenate([U[: k + 1], [u], U[k + 1 :]])
    return NurbsCurve(H[:, :-1] / H[:, -1:], H[:, -1], p, U)


def direct_from_cut_old(tail, goal, yaw_goal, min_turn_radius_m):
    from companion.planning.initial_path import kept_start

    kept = kept_start(tail)
    if kept is None:
        return None
    cp, w, u4, u5 = kept
    goal = np.asarray(goal, dtype=float)
    d = np.array([np.cos(yaw_goal), np.sin(yaw_goal)])
    dist = float(np.linalg.norm(goal - cp[2]))
    n = int(np.clip(round(dist / 250.0) + 6, 7, 16))
    lam = max(min(dist / 3.0, 3.0 * min_turn_radius_m), 1.0)
    end = [goal - lam * d, goal - (2.0 / 3.0) * lam * d, goal]
    inner = [cp[2] + t * (end[0] - cp[2]) for t in np.linspace(0.0, 1.0, n - 4)[1:-1]]
    P = np.vstack([cp[:3], inner, end])
    weights = np.concatenate([w[:3], np.ones(n - 3)])
    rest = np.linspace(u5, 1.0, n - 4)[1:-1]
    knots = np.concatenate([np.zeros(4), [u4, u5], rest, np.ones(4)])
    try:
        return NurbsCurve(P, weights, 3, knots)
    except ValueError:
        return None


def curve_arrays(c):
    return None if c is None else (c.control_points, c.weights, c.degree, c.knots, c._homogeneous)


def test_refine_and_the_fresh_path_from_a_cut_match_the_numpy_forms():
    from companion.planning.initial_path import direct_from_cut, refine

    rng = np.random.default_rng(21)
    fresh = 0
    for _ in range(600):
        curve = random_curve(rng, d=int(rng.choice([2, 3])))
        n_target = int(rng.integers(curve.n_ctrl - 1, curve.n_ctrl + 12))
        new, old = curve_arrays(refine(curve, n_target)), curve_arrays(refine_old(curve, n_target))
        assert all(same(a, b) for a, b in zip(new, old, strict=True))
        tail = random_curve(rng, n=int(rng.integers(5, 18)), p=int(rng.choice([2, 3, 3])))
        goal = tail.control_points[0] + rng.normal(size=2) * rng.choice([10.0, 500.0, 5000.0])
        if rng.random() < 0.05:
            goal = tail.control_points[2].copy()  # no distance left
        yaw, radius = float(rng.uniform(-4, 4)), float(rng.choice([100.0, 30.0]))
        new, old = (
            direct_from_cut(tail, goal, yaw, radius),
            direct_from_cut_old(tail, goal, yaw, radius),
        )
        assert (new is None) == (old is None)
        if new is not None:
            fresh += 1
            assert all(
                same(a, b) for a, b in zip(curve_arrays(new), curve_arrays(old), strict=True)
            )
    assert fresh > 200
    # a u5 so close to 1 that the uniform interior knots collapse onto it: both refuse
    tail = NurbsCurve(np.zeros((8, 2)) + np.arange(8)[:, None], None, 3,
                      [0, 0, 0, 0, 0.5, 1 - 1e-16, 1 - 1e-16, 1 - 1e-16, 1, 1, 1, 1])  # fmt: skip
    goal = np.array([1e5, 0.0])
    assert (
        direct_from_cut(tail, goal, 0.0, 100.0)
        is None
        is direct_from_cut_old(tail, goal, 0.0, 100.0)
    )


# ---------------------------------------------------------------------------- traffic


def traffic_ok_old(table: CurveTable, intr: Intruders, lim: PlanningLimits):
    if len(intr) == 0:
        return True, 0.0
    arc = table.arc_m
    if lim.use_vo and lim.vo_whole_path and lim.vo_remaining_horizon:
        marks = np.arange(0.0, arc[-1] + lim.vo_spacing_m, lim.vo_spacing_m)
        idx = np.unique(np.minimum(np.searchsorted(arc, marks), arc.size - 1))
    elif lim.use_vo:
        marks = np.arange(0.0, 1.2 * lim.airspeed_m_s * lim.horizon_s, lim.vo_spacing_m)
        idx = np.unique(np.minimum(np.searchsorted(arc, marks), arc.size - 1))
    else:
        idx = np.arange(arc.size)
    v = traffic_violation(
        table.points_m[None, idx], table.tangents[None, idx], arc[None, idx], intr, lim
    )
    viol = float(np.maximum(v, 0.0).sum())
    return viol == 0.0, viol


def test_traffic_ok_matches_traffic_violation():
    rng = np.random.default_rng(14)
    limits = [
        LIM,
        replace(LIM, use_vo=False),
        replace(LIM, vo_whole_path=True),
        replace(LIM, vo_remaining_horizon=False),
        replace(LIM, vo_spacing_m=7.0, horizon_s=35.0),
    ]
    violated = 0
    for _ in range(500):
        tab = random_table(rng)
        intr = random_intruders(rng, tab.points_m[int(rng.integers(tab.s.size))])
        for lim in limits:
            new, old = traffic_ok(tab, intr, lim), traffic_ok_old(tab, intr, lim)
            assert new[0] == old[0] and same(new[1], old[1]), (new, old)
            violated += not new[0]
    assert violated > 200
    assert traffic_ok(tab, Intruders.empty(), LIM) == (True, 0.0)


def intruders_at_cut_old(tracks, pos, now, t_cut, lim, flags):
    rows = []
    for tr in tracks:
        p0, v = tr.position_ned_m[:2], tr.velocity_ned_m_s[:2]
        if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(v)) and np.isfinite(tr.t_s)):
            flags.add("bad_track")
            continue
        dist = float(np.hypot(*(p0 - pos)))
        if dist > lim.view_range_m:
            continue
        rows.append((tr.predict(t_cut if lim.use_vo else now).position_ned_m[:2], v, dist))
    if not rows:
        return Intruders.empty()
    P = np.array([r[0] for r in rows])
    V = np.array([r[1] for r in rows], dtype=float)
    dist = np.array([r[2] for r in rows])
    R = np.full(len(rows), lim.vo_radius_m)
    inside = dist < lim.vo_radius_m
    if inside.any():
        flags.add("intruder_inside_safe_radius")
        R = np.where(inside, 0.9 * dist, R)
    return Intruders(P, V, R)


def test_compiled_hypot_is_numpys():
    from companion.planning.traffic import _hypot

    rng = np.random.default_rng(24)
    x = rng.normal(size=20000) * 10.0 ** rng.integers(-300, 300, 20000)
    y = rng.normal(size=20000) * 10.0 ** rng.integers(-300, 300, 20000)
    x[:8] = [np.inf, -np.inf, np.nan, 0.0, -0.0, 5e-324, 1e308, 3.0]
    y[:8] = [np.nan, 1.0, np.inf, -0.0, 0.0, 5e-324, 1e308, 4.0]
    assert all(
        same(_hypot(float(a), float(b)), float(np.hypot(a, b))) for a, b in zip(x, y, strict=True)
    )


def test_intruders_at_cut_matches_the_numpy_form():
    rng = np.random.default_rng(15)
    for _ in range(1500):
        pos = rng.normal(size=2) * 1e3
        tracks = []
        for i in range(int(rng.integers(0, 5))):
            p = pos + rng.normal(size=2) * rng.choice([30.0, 300.0, 1500.0])
            v = rng.normal(size=2) * 30.0
            if rng.random() < 0.1:
                p[int(rng.integers(2))] = rng.choice([np.nan, np.inf])
            if rng.random() < 0.05:
                v[0] = np.nan
            tracks.append(Track.level(i, float(rng.uniform(0, 5)), *p, *v))
        lim = LIM if rng.random() < 0.7 else replace(LIM, use_vo=False)
        now = float(rng.uniform(5, 10))
        f_new: set[str] = set()
        f_old: set[str] = set()
        new = intruders_at_cut(tracks, pos, now, now + 0.1, lim, f_new)
        old = intruders_at_cut_old(tracks, pos, now, now + 0.1, lim, f_old)
        assert f_new == f_old
        for a, b in (
            (new.pos_m, old.pos_m),
            (new.vel_m_s, old.vel_m_s),
            (new.radius_m, old.radius_m),
        ):
            assert same(a, b)


# ---------------------------------------------------------------------------- problem


def geometry_old(base: NurbsCurve, limits: PlanningLimits, goal_pose):
    """What CurveProblem.__init__ derived from the base curve before (numpy)."""
    P0 = np.ascontiguousarray(np.asarray(base.control_points, dtype=float)[:, :2])
    w0 = np.asarray(base.weights, dtype=float)
    s = sample_parameters(base.knots, limits.samples_per_span)
    basis = SampledBasis(base.degree, base.knots, s, check=False)
    m = s.size
    stride = max(1, int(limits.geometry_stride))
    geo_idx = np.unique(np.concatenate([np.arange(0, m, stride), [m - 1]]))
    first, band = basis.band
    cols = first[:, None] + np.arange(band.shape[2])[None, :]
    hw = band[0] * w0[cols]
    pts0 = np.einsum("mb,mbd->md", hw, P0[cols]) / (hw.sum(axis=1)[:, None])
    base_points = pts0[geo_idx]
    seg0 = np.linalg.norm(np.diff(base_points, axis=0), axis=1)
    arc0 = np.concatenate([[0.0], np.cumsum(seg0)])
    s_tau = limits.airspeed_m_s * limits.horizon_s
    m_tau = int(min(arc0.size, np.searchsorted(arc0, 1.2 * s_tau) + 2))
    if limits.vo_whole_path and limits.vo_remaining_horizon:
        m_tau = arc0.size
    step = max(1, int(round(limits.vo_spacing_m / max(arc0[-1] / (arc0.size - 1), 1e-9))))
    cap = np.inf
    if goal_pose is not None:
        way = float(np.linalg.norm(np.asarray(goal_pose[0], dtype=float)[:2] - pts0[0]))
        cap = limits.length_cap_factor * (way + 2.0 * np.pi * limits.min_turn_radius_m)
    return dict(
        s=s, first=first, band=band, geo_idx=geo_idx, s_geo=s[geo_idx],
        base_points_m=base_points, base_arc_m=arc0, base_length_m=float(arc0[-1]),
        vo_idx=np.arange(0, m_tau, step), length_cap_m=cap,
    )  # fmt: skip


def bounds_old(problem: CurveProblem, limits: PlanningLimits, lam_bounds_m, start, goal):
    k = problem.k
    P = problem.P0
    n = problem.n
    chord = float(np.linalg.norm(P[-1] - P[0]))
    if lam_bounds_m is None:
        lam_bounds_m = (20.0, max(60.0, 0.45 * max(chord, 1.0)))
    lo_b = [[-limits.dp_bound_m, limits.dp_bound_m]] * (2 * k)
    lo_b += [[-limits.dw_bound, limits.dw_bound]] * k
    x0 = [0.0] * (3 * k)
    if start is not None and n >= 6:
        lam1 = float(np.dot(P[2] - np.asarray(start[0], float)[:2], problem.d_start))
        lo_b.append([min(lam_bounds_m[0], lam1), max(lam_bounds_m[1], lam1)])
        x0.append(lam1)
    if goal is not None and n >= 6:
        lam2 = float(np.dot(np.asarray(goal[0], float)[:2] - P[n - 3], problem.d_goal))
        lo_b.append([min(lam_bounds_m[0], lam2), max(lam_bounds_m[1], lam2)])
        x0.append(lam2)
    return np.asarray(lo_b, dtype=float).reshape(-1, 2), np.asarray(x0, dtype=float)


def assemble_old(problem: CurveProblem, f, g_kappa, g_zone, g_traffic, length):
    lim = problem.limits
    if not np.isfinite(problem.length_cap_m):
        g_len = np.full(length.shape, -1.0)
    else:
        g = lim.length_cap_weight * (length - problem.length_cap_m)
        g_len = np.where(np.isnan(g), np.inf, g)
    if lim.zone_weight != 1.0:
        g_zone = np.where(g_zone > 0.0, lim.zone_weight * g_zone, g_zone)
    g = np.stack([g_kappa, g_zone, g_traffic, g_len], axis=1)
    return np.where(np.isfinite(f), f, np.inf), g


def random_problem(rng, limits=LIM):
    curve = random_curve(rng, n=int(rng.integers(4, 24)), p=int(rng.choice([2, 3, 3, 3])))
    goal = (curve.control_points[-1] + rng.normal(size=2), float(rng.uniform(-3, 3)))
    start = (curve.control_points[0], float(rng.uniform(-3, 3))) if rng.random() < 0.3 else None
    lam = None if rng.random() < 0.7 else (10.0, 300.0)
    kw = dict(goal_pose=goal if rng.random() < 0.9 else None, start_pose=start)
    kw["intruders"] = random_intruders(rng, curve.control_points[0, :2])
    kw["max_free"] = None if rng.random() < 0.3 else int(rng.integers(0, 8))
    return CurveProblem(curve, limits, lam_bounds_m=lam, **kw), kw, lam


def test_problem_construction_matches_the_numpy_forms():
    rng = np.random.default_rng(16)
    limits = [
        LIM,
        replace(LIM, geometry_stride=1, samples_per_span=7),
        replace(LIM, vo_whole_path=True),
    ]
    for i in range(500):
        lim = limits[i % len(limits)]
        prob, kw, lam = random_problem(rng, lim)
        old = geometry_old(prob.base, lim, kw["goal_pose"])
        for name, value in old.items():
            new = (
                prob.basis.band[0 if name == "first" else 1]
                if name in ("first", "band")
                else getattr(prob, name)
            )
            assert same(new, value), name
        assert prob.basis.s is prob.s and not prob.basis.band[1].flags.writeable
        b_old, x_old = bounds_old(prob, lim, lam, kw["start_pose"], kw["goal_pose"])
        assert same(prob.bounds, b_old) and same(prob.x0, x_old) and prob.dim == x_old.size


def decode_old(problem: CurveProblem, X):
    X = np.atleast_2d(np.asarray(X, dtype=float))
    N = X.shape[0]
    k = problem.k
    P = np.broadcast_to(problem.P0, (N, problem.n, 2)).copy()
    w = np.broadcast_to(problem.w0, (N, problem.n)).copy()
    if k:
        P[:, problem.free_idx] += X[:, : 2 * k].reshape(N, k, 2)
        w[:, problem.free_idx] *= np.exp(X[:, 2 * k : 3 * k])
    col = 3 * k
    if problem.has_start:
        lam = X[:, col][:, None]
        P[:, 1] = problem.s_pt + (2.0 / 3.0) * lam * problem.d_start
        P[:, 2] = problem.s_pt + lam * problem.d_start
        col += 1
    if problem.has_goal:
        lam = X[:, col][:, None]
        P[:, problem.n - 3] = problem.g_pt - lam * problem.d_goal
        P[:, problem.n - 2] = problem.g_pt - (2.0 / 3.0) * lam * problem.d_goal
    return P, w


def test_decode_matches_the_numpy_form():
    rng = np.random.default_rng(23)
    for i in range(400):
        prob, kw, _ = random_problem(rng)
        if i % 10 == 0 and prob.n >= 8:  # given free points, one twice (numpy's += keeps one)
            free = np.array([3, 4, 4, prob.n - 4])
            prob = CurveProblem(
                prob.base,
                LIM,
                free_idx=free,
                goal_pose=kw["goal_pose"],
                start_pose=kw["start_pose"],
            )
        X = prob.x0 + rng.normal(size=(int(rng.integers(1, 12)), prob.dim)) * 50.0
        for a, b in zip(prob.decode(X), decode_old(prob, X), strict=True):
            assert same(a, b)
        curve = prob.curve(X[0])
        P, w = decode_old(prob, X[:1])
        assert same(curve.control_points, P[0]) and same(curve.weights, w[0])
    prob = CurveProblem(random_curve(rng, n=9, p=3), LIM, goal_pose=(np.zeros(2), 0.0))
    with pytest.raises(ValueError, match="X must have shape"):
        prob.decode(np.zeros((2, prob.dim - 1)))


def test_evaluate_assembles_as_the_numpy_form():
    rng = np.random.default_rng(17)
    lims = [LIM, replace(LIM, zone_weight=1.0), replace(LIM, length_cap_weight=3.0)]
    for i in range(300):
        prob, _, _ = random_problem(rng, lims[i % 3])
        X = prob.x0 + rng.normal(size=(int(rng.integers(1, 30)), prob.dim)) * 30.0
        X = np.clip(X, prob.bounds[:, 0], prob.bounds[:, 1])
        f, g = prob.evaluate(X)
        raw = problem_mod.evaluate_population(np.ascontiguousarray(X), *prob._kernel_args())
        gz = np.full(X.shape[0], -1.0)
        f_old, g_old = assemble_old(prob, raw[0], raw[1], gz, raw[2], raw[3])
        assert same(f, f_old) and same(g, g_old)
    # the branches: NaN and inf costs and lengths, positive zone terms, no length cap
    N = 64
    vals = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0, 1.5, -2.0, 1e300], size=(5, N))
    for cap in (np.inf, 1234.5, np.nan):
        prob.length_cap_m = cap
        for zw in (1.0, 1000.0):
            prob.limits = replace(LIM, zone_weight=zw)
            new = problem_mod._assemble_kernel(*vals, float(cap), prob.limits.length_cap_weight, zw)
            assert all(same(a, b) for a, b in zip(new, assemble_old(prob, *vals), strict=True))
            no_zones = vals.copy()
            no_zones[2] = -1.0  # what evaluate passed without zones: np.full(N, -1.0)
            args = float(cap), prob.limits.length_cap_weight, zw
            empty = problem_mod._assemble_kernel(*vals[:2], np.empty(0), *vals[3:], *args)
            old = assemble_old(prob, *no_zones)
            assert all(same(a, b) for a, b in zip(empty, old, strict=True))


# ---------------------------------------------------------------------------- candidates


def detour_profile_old(arc_m, end_m, amplitude_m, kappa_budget_per_m):
    arc = np.asarray(arc_m, dtype=float)
    if end_m <= 0.0 or amplitude_m <= 0.0:
        return np.zeros_like(arc)
    ramp = min(np.pi * np.sqrt(amplitude_m / (2.0 * kappa_budget_per_m)), 0.5 * end_m)
    amp = min(amplitude_m, 2.0 * kappa_budget_per_m * ramp * ramp / np.pi**2)
    up = 0.5 * (1.0 - np.cos(np.pi * np.clip(arc / ramp, 0.0, 1.0)))
    down = 0.5 * (1.0 - np.cos(np.pi * np.clip((end_m - arc) / ramp, 0.0, 1.0)))
    return amp * up * down


def test_detour_profile_matches_the_numpy_form():
    rng = np.random.default_rng(19)
    for _ in range(3000):
        arc = np.sort(rng.uniform(-50.0, 3000.0, int(rng.integers(1, 9))))
        end = float(rng.choice([0.0, -1.0, rng.uniform(1.0, 3000.0)]))
        amp = float(rng.choice([0.0, 60.0, 120.0, 320.0, rng.uniform(0.0, 500.0)]))
        budget = float(rng.choice([0.0045, rng.uniform(1e-4, 0.02)]))
        assert same(
            cand_mod.detour_profile(arc, end, amp, budget),
            detour_profile_old(arc, end, amp, budget),
        )


def control_arcs_old(problem: CurveProblem):
    U = np.asarray(problem.base.knots, dtype=float)
    p = problem.base.degree
    xi = np.array([U[i + 1 : i + p + 1].mean() for i in range(problem.n)])
    return np.interp(xi, problem.s_geo, problem.base_arc_m), xi


def warm_start_old(problem, *, pop_size, detour_offsets_m: Sequence[float], init_sigma, rng):
    k = problem.k
    rows = [problem.x0]
    width = problem.bounds[:, 1] - problem.bounds[:, 0]
    sigma = init_sigma * width
    if k:
        idx = problem.free_idx
        a_ctrl, xi = control_arcs_old(problem)
        a_free = a_ctrl[idx]
        a_end = float(a_ctrl[min(idx[-1] + 1, problem.n - 1)])
        tang = np.asarray(problem.base.derivative(xi[idx]), dtype=float)[:, :2]
        normal = np.stack([-tang[:, 1], tang[:, 0]], axis=1)
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
        budget = 0.5 * problem.limits.kappa_plan_per_m
        seen: set[float] = set()
        for off in detour_offsets_m:
            prof = detour_profile_old(a_free, a_end, float(off), budget)
            key = round(float(prof.max(initial=0.0)), 1)
            if key <= 0.0 or key in seen:
                continue
            seen.add(key)
            for sign in (1.0, -1.0):
                x = problem.x0.copy()
                x[: 2 * k] = (sign * prof[:, None] * normal).reshape(-1)
                rows.append(x)
        gaps = np.linalg.norm(np.diff(problem.P0, axis=0), axis=1)
        local = np.minimum(gaps[idx - 1], gaps[np.minimum(idx, gaps.size - 1)])
        sigma = sigma.copy()
        sigma[: 2 * k] = np.minimum(sigma[: 2 * k], 0.1 * np.repeat(local, 2))
    while len(rows) < pop_size:
        rows.append(problem.x0 + sigma * rng.standard_normal(problem.dim))
    X = np.array(rows[: max(pop_size, 1)])
    return np.clip(X, problem.bounds[:, 0], problem.bounds[:, 1])


def test_warm_start_population_matches_the_row_by_row_form():
    rng = np.random.default_rng(18)
    for _ in range(300):
        prob, _, _ = random_problem(rng)
        kw = dict(
            pop_size=int(rng.choice([0, 1, 3, 9, 20, 40])),
            detour_offsets_m=(60.0, 120.0, 200.0, 320.0)[: int(rng.integers(0, 5))],
            init_sigma=float(rng.choice([0.0, 0.02, 0.3])),
        )
        seed = int(rng.integers(2**31))
        r_new, r_old = np.random.default_rng(seed), np.random.default_rng(seed)
        new = cand_mod.warm_start_population(prob, rng=r_new, **kw)
        old = warm_start_old(prob, rng=r_old, **kw)
        assert same(new, old)
        assert r_new.bit_generator.state == r_old.bit_generator.state  # the same draws
        assert all(
            same(a, b)
            for a, b in zip(cand_mod._control_arcs(prob), control_arcs_old(prob), strict=True)
        )


# ---------------------------------------------------------------------------- evaluate_population
# the previous kernel, verbatim (compiled the same way: numba, no fast-math)


@njit
def _fold_old(total: float, top: float, nan: bool, x: float) -> tuple[float, float, bool]:
    """One value into a row aggregate (sum of positives, max, NaN seen)."""
    if x != x:
        return total, top, True
    if x > 0.0:
        total += x
    if x > top:
        top = x
    return total, top, nan


@njit
def _finish_old(total: float, top: float, nan: bool, count: int) -> float:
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


@njit
def evaluate_population_old(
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
    """``kernels.evaluate_population`` as it was before its passes were vectorised: one loop
    over the samples, candidates innermost, accumulators in arrays."""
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
            tk[i], mk[i], nk[i] = _fold_old(tk[i], mk[i], nk[i], 100.0 * (kappa * inv_plan - 1.0))
        g = is_geo[j]
        if g >= 0:
            for i in range(N):
                pts_geo[i, g, 0] = cs[0, i]
                pts_geo[i, g, 1] = cs[1, i]
                d1_geo[i, g, 0] = cs[2, i]
                d1_geo[i, g, 1] = cs[3, i]
    for i in range(N):
        gk_out[i] = _finish_old(tk[i], mk[i], nk[i], m)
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
                    tt, mt, nt = _fold_old(tt, mt, nt, intr_R[q] - math.sqrt(dn * dn + de * de))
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
                    tt, mt, nt = _fold_old(tt, mt, nt, -np.inf)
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
                tt, mt, nt = _fold_old(tt, mt, nt, intr_R[q] - math.sqrt(rx * rx + ry * ry))
        gv_out[i] = _finish_old(tt, mt, nt, count) if n_intr else -1.0
    return f_out, gk_out, gv_out, len_out, pts_geo


def kernel_cases(rng):
    """Random problems (degrees 1 to 5, so band widths 2 to 6; with and without VO, start and
    goal handles, intruders) with populations of 0 to 25 candidates around x0."""
    limits = [
        LIM,
        replace(LIM, use_vo=False),
        replace(LIM, vo_whole_path=True),
        replace(LIM, vo_remaining_horizon=False),
        replace(LIM, geometry_stride=1, samples_per_span=7),
    ]
    for i in range(160):
        lim = limits[i % len(limits)]
        if i % 4 == 3:  # other degrees than random_problem draws
            curve = random_curve(rng, n=int(rng.integers(7, 20)), p=int(rng.choice([1, 4, 5])))
            goal = (curve.control_points[-1] + rng.normal(size=2), float(rng.uniform(-3, 3)))
            intr = random_intruders(rng, curve.control_points[0, :2])
            prob = CurveProblem(curve, lim, goal_pose=goal, intruders=intr)
        else:
            prob, _, _ = random_problem(rng, lim)
        N = int(rng.choice([0, 1, 2, 3, 4, 5, 7, 10, 16, 25]))
        X = prob.x0 + rng.normal(size=(N, prob.dim)) * rng.choice([1.0, 30.0, 300.0])
        X = np.ascontiguousarray(np.clip(X, prob.bounds[:, 0], prob.bounds[:, 1]))
        yield prob, X


def test_evaluate_population_matches_the_plain_loop():
    """Every output byte for byte: a reordered sum, a fused multiply-add or a dropped 0.0 start
    of a sum in the vectorised passes changes bits here."""
    from companion.planning import kernels

    rng = np.random.default_rng(29)
    widths = set()
    for prob, X in kernel_cases(rng):
        args = prob._kernel_args()
        widths.add(args[6].shape[2])
        new = kernels.evaluate_population(X, *args)
        old = evaluate_population_old(X, *args)
        assert len(new) == len(old) == 5
        assert all(same(a, b) for a, b in zip(new, old, strict=True))
    assert widths >= {2, 3, 4, 5, 6}


def test_evaluate_population_signed_zeros_nans_and_cusps_as_the_plain_loop():
    from companion.planning import kernels

    rng = np.random.default_rng(31)
    curve = random_curve(rng, n=12, p=3)
    prob = CurveProblem(curve, LIM, goal_pose=(curve.control_points[-1] + 5.0, 0.3))
    args = list(prob._kernel_args())
    X = np.ascontiguousarray(prob.x0 + rng.normal(size=(9, prob.dim)))
    # every x -0.0: the sums of -0.0 products start from 0.0, so they come out +0.0
    args[0] = args[0].copy()
    args[0][:, 0] = -0.0
    Xz = X.copy()
    Xz[:, 0 : 2 * prob.k : 2] = -0.0
    Xz[:, 3 * prob.k :] = 0.0  # goal handle length 0: no other x
    args[4] = np.array([0.0, 0.0, 0.0, 0.0, 0.0])
    new = kernels.evaluate_population(Xz, *args)
    old = evaluate_population_old(Xz, *args)
    assert all(same(a, b) for a, b in zip(new, old, strict=True))
    assert (old[4][..., 0] == 0.0).all() and not np.signbit(old[4][..., 0]).any()
    # NaN and inf candidates
    Xn = X.copy()
    Xn[1, 0] = np.nan
    Xn[2, 2 * prob.k] = 800.0  # a weight of e**800 = inf
    Xn[3, 2 * prob.k] = -800.0  # a weight of 0
    args = prob._kernel_args()
    new = kernels.evaluate_population(Xn, *args)
    old = evaluate_population_old(Xn, *args)
    assert all(same(a, b) for a, b in zip(new, old, strict=True))
    # a cusp (no first derivative at a sample): the plain loop raised numba's
    # ZeroDivisionError (a lost replan in a flight); the kernel counts it as violating the
    # curvature bound by +inf, and the rest of its outputs are those of the curve without it
    band = args[6].copy()
    band[1, 5, :] = 0.0
    cusp = (*args[:6], band, *args[7:])
    with pytest.raises(ZeroDivisionError):
        evaluate_population_old(X, *cusp)
    f, gk, gv, length, pts = kernels.evaluate_population(X, *cusp)
    assert np.all(gk == np.inf)
    ref = kernels.evaluate_population(X, *args)
    assert same(f, ref[0]) and same(length, ref[3]) and same(pts, ref[4])


def test_fast_paths_are_in_use():
    """The oracles above compare different code: the modules' paths are the compiled ones."""
    assert hasattr(nurbs_mod, "_split_kernel") and hasattr(basis_mod, "_knots_code")
    assert hasattr(problem_mod, "_base_geometry") and hasattr(problem_mod, "_assemble_kernel")
