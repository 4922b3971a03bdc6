"""SampledBasis (the batched hot path) against per-curve NurbsCurve evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from companion.planning import NurbsCurve, SampledBasis
from companion.planning.basis import basis_matrices, curvature_from_derivatives
from companion.planning.nurbs import clamped_uniform_knots


def population(rng: np.random.Generator, N: int, n: int, d: int):
    return rng.uniform(-300.0, 300.0, (N, n, d)), rng.uniform(0.2, 5.0, (N, n))


@settings(max_examples=25, deadline=None)
@given(
    degree=st.integers(1, 6),
    extra=st.integers(0, 6),
    dim=st.sampled_from([2, 3]),
    N=st.integers(1, 6),
    uniform=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_batched_equals_per_curve(degree, extra, dim, N, uniform, seed):
    rng = np.random.default_rng(seed)
    n = degree + 1 + extra
    knots = clamped_uniform_knots(n, degree)
    if not uniform:
        knots[degree + 1 : n] = np.sort(rng.uniform(0.01, 0.99, n - degree - 1))
    s = np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, 9)])
    P, w = population(rng, N, n, dim)
    basis = SampledBasis(degree, knots, s)
    pts, d1, d2 = basis.evaluate(P, w)
    assert pts.shape == d1.shape == d2.shape == (N, s.size, dim)
    kappa = basis.curvature_from_derivatives(d1, d2)
    assert kappa.shape == (N, s.size)
    for i in range(N):
        curve = NurbsCurve(P[i], w[i], degree, knots)
        c0, c1, c2 = curve.derivatives(s, 2)
        scale = float(np.abs(P[i]).max())
        np.testing.assert_allclose(pts[i], c0, rtol=0, atol=1e-11 * scale)
        for ours, ref in ((d1[i], c1), (d2[i], c2)):
            size = np.linalg.norm(ref, axis=1)
            assert np.all(np.linalg.norm(ours - ref, axis=1) <= 1e-9 * size + 1e-12 * size.max())
        floor = np.linalg.norm(c2, axis=1) / np.linalg.norm(c1, axis=1) ** 2  # natural scale
        ref_kappa = curve.curvature(s)
        assert np.all(np.abs(kappa[i] - ref_kappa) <= 1e-8 * ref_kappa + 1e-12 * floor)


def test_results_survive_later_calls():
    # The evaluator reuses scratch buffers; returned arrays must not alias them.
    rng = np.random.default_rng(0)
    basis = SampledBasis(3, clamped_uniform_knots(8, 3), np.linspace(0, 1, 16))
    P1, w1 = population(rng, 4, 8, 2)
    first = [x.copy() for x in basis.evaluate(P1, w1)]
    kept = basis.evaluate(P1, w1)
    P2, w2 = population(rng, 4, 8, 2)
    basis.evaluate(P2, w2)
    basis.evaluate(P2[:3], w2[:3])  # another batch size too
    for a, b in zip(first, kept, strict=True):
        np.testing.assert_array_equal(a, b)


def test_basis_matrices_match_scipy_derivative_objects_and_partition_unity():
    rng = np.random.default_rng(4)
    for p in range(1, 7):
        n = p + 1 + int(rng.integers(0, 5))
        knots = clamped_uniform_knots(n, p)
        s = np.linspace(0, 1, 31)
        mats = basis_matrices(p, knots, s, 3)
        np.testing.assert_allclose(mats[0].sum(axis=1), 1.0, rtol=1e-14)
        np.testing.assert_allclose(mats[1].sum(axis=1), 0.0, atol=1e-10)
        assert np.all(mats[0] >= -1e-15)
        for i in range(n):
            coef = np.zeros(n)
            coef[i] = 1.0
            spline = BSpline(knots, coef, p)
            for k in range(min(3, p) + 1):
                np.testing.assert_allclose(
                    mats[k][:, i], spline.derivative(k)(s), rtol=1e-10, atol=1e-10
                )


def test_circle_population_has_constant_curvature():
    w = math.sqrt(0.5)
    square = np.array(
        [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0)]
    )
    knots = [0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1]
    radii = np.array([1.0, 40.0, 1234.5])
    P = radii[:, None, None] * square[None]
    weights = np.tile([1, w, 1, w, 1, w, 1, w, 1], (3, 1))
    basis = SampledBasis(2, knots, np.linspace(0, 1, 41))
    _, d1, d2 = basis.evaluate(P, weights)
    kappa = curvature_from_derivatives(d1, d2)
    np.testing.assert_allclose(kappa, np.broadcast_to(1.0 / radii[:, None], kappa.shape), rtol=1e-9)


def test_curvature_from_derivatives_2d_3d_and_cusp():
    d1 = np.array([[2.0, 0.0], [0.0, 0.0]])
    d2 = np.array([[0.0, 8.0], [1.0, 1.0]])
    kappa = curvature_from_derivatives(d1, d2)
    assert kappa[0] == pytest.approx(8.0 * 2.0 / 8.0)
    assert kappa[1] == math.inf
    k3 = curvature_from_derivatives(np.array([2.0, 0.0, 0.0]), np.array([0.0, 0.0, 8.0]))
    assert float(k3) == pytest.approx(2.0)
    # Dimensions other than 2 and 3 use Lagrange's identity.
    k4 = curvature_from_derivatives(np.array([2.0, 0.0, 0.0, 0.0]), np.array([0, 0, 0, 8.0]))
    assert float(k4) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="d1 and d2"):
        curvature_from_derivatives(np.zeros((3, 2)), np.zeros((3, 3)))


def test_sampled_basis_attributes_are_read_only():
    basis = SampledBasis(3, clamped_uniform_knots(6, 3), [0.0, 0.5, 1.0])
    assert basis.n_ctrl == 6 and basis.n_samples == 3 and basis.matrices.shape == (3, 3, 6)
    with pytest.raises(ValueError):
        basis.s[0] = 0.3
    with pytest.raises(ValueError):
        basis.matrices[0, 0, 0] = 1.0
    curve = NurbsCurve(np.ones((6, 2)) * np.arange(6)[:, None], degree=3)
    np.testing.assert_array_equal(curve.sampled_basis([0.0, 0.5, 1.0]).matrices, basis.matrices)


def test_basis_band_matches_scipy_on_uneven_and_repeated_knots():
    """The compiled band (``basis_matrices``' source) at samples anywhere, knots included,
    with repeated interior knots: scipy's BSpline is the oracle."""
    rng = np.random.default_rng(11)
    for trial in range(120):
        p = int(rng.integers(1, 6))
        n = int(rng.integers(p + 1, 16))
        inner = np.sort(rng.random(n - p - 1))
        if trial % 3 == 0 and inner.size > 1:
            inner[1] = inner[0]
        knots = np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])
        s = np.concatenate([rng.random(40), [0.0, 1.0], inner])
        mats = basis_matrices(p, knots, s, 2)
        spline = BSpline(knots, np.eye(n), p, extrapolate=False)
        for k in range(3):
            np.testing.assert_allclose(mats[k], spline(s, nu=k), rtol=1e-9, atol=1e-9)
