"""NurbsCurve against oracles: geomdl (random rational curves), the exact rational circle, quad."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geomdl import NURBS
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from companion.planning import NurbsCurve
from companion.planning.nurbs import clamped_uniform_knots

SETTINGS = settings(max_examples=40, deadline=None)


@st.composite
def rational_curves(draw, min_degree: int = 2, max_degree: int = 5) -> NurbsCurve:
    """Random rational curve: degree 2-5, d = 2 or 3, weights in [0.2, 5], uniform/random knots."""
    p = draw(st.integers(min_degree, max_degree))
    n = draw(st.integers(p + 1, p + 6))
    dim = draw(st.sampled_from([2, 3]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    points = rng.uniform(-100.0, 100.0, (n, dim))
    weights = rng.uniform(0.2, 5.0, n)
    if draw(st.booleans()):
        knots = None
    else:
        interior = np.sort(rng.uniform(0.02, 0.98, n - p - 1))
        if interior.size >= 2 and p >= 2 and draw(st.booleans()):
            interior[1] = interior[0]  # a double interior knot (continuity C^(p-2))
        knots = np.concatenate([np.zeros(p + 1), interior, np.ones(p + 1)])
    return NurbsCurve(points, weights, p, knots)


def geomdl_curve(curve: NurbsCurve) -> NURBS.Curve:
    crv = NURBS.Curve()
    crv.degree = curve.degree
    # geomdl's ctrlptsw are homogeneous (weighted) points [w x, w y, (w z,) w].
    homogeneous = np.concatenate(
        [curve.control_points * curve.weights[:, None], curve.weights[:, None]], axis=1
    )
    crv.ctrlptsw = homogeneous.tolist()
    crv.knotvector = curve.knots.tolist()
    return crv


def params(seed: int, count: int = 12) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, count)])


def curvature_by_projection(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Independent formula: kappa = |component of C'' normal to C'| / |C'|^2."""
    speed = np.linalg.norm(d1, axis=-1)
    tangent = d1 / speed[..., None]
    normal = d2 - np.sum(d2 * tangent, axis=-1)[..., None] * tangent
    return np.linalg.norm(normal, axis=-1) / speed**2


def test_geomdl_weight_convention_is_homogeneous():
    # A quarter circle: only the homogeneous (weighted-point) reading of ctrlptsw gives radius 1.
    w = math.sqrt(0.5)
    curve = NurbsCurve([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], [1.0, w, 1.0], degree=2)
    point = geomdl_curve(curve).evaluate_single(0.3)
    assert math.hypot(*point) == pytest.approx(1.0, abs=1e-14)


@SETTINGS
@given(curve=rational_curves(), seed=st.integers(0, 2**16))
def test_agrees_with_geomdl(curve: NurbsCurve, seed: int):
    s = params(seed)
    ref = np.array([geomdl_curve(curve).derivatives(float(u), order=2) for u in s])
    ref_c, ref_d1, ref_d2 = ref[:, 0], ref[:, 1], ref[:, 2]
    c, d1, d2 = curve.derivatives(s, 2)

    scale = max(1.0, float(np.abs(curve.control_points).max()))
    assert np.all(np.linalg.norm(c - ref_c, axis=1) <= 1e-9 * scale)
    np.testing.assert_allclose(curve.evaluate(s), ref_c, rtol=0, atol=1e-9 * scale)
    for ours, theirs in ((d1, ref_d1), (d2, ref_d2)):
        size = np.linalg.norm(theirs, axis=1)
        err = np.linalg.norm(ours - theirs, axis=1)
        assert np.all(err <= 1e-6 * size + 1e-12 * size.max())
    np.testing.assert_array_equal(curve.derivative(s, 1), d1)
    np.testing.assert_array_equal(curve.derivative(s, 2), d2)

    kappa_ref = curvature_by_projection(ref_d1, ref_d2)
    floor = np.linalg.norm(ref_d2, axis=1) / np.linalg.norm(ref_d1, axis=1) ** 2
    assert np.all(np.abs(curve.curvature(s) - kappa_ref) <= 1e-6 * kappa_ref + 1e-9 * floor)


@settings(max_examples=15, deadline=None)
@given(curve=rational_curves(min_degree=3), seed=st.integers(0, 2**16))
def test_third_derivative_agrees_with_geomdl(curve: NurbsCurve, seed: int):
    s = params(seed, 5)
    ref = np.array([geomdl_curve(curve).derivatives(float(u), order=3)[3] for u in s])
    size = np.linalg.norm(ref, axis=1)
    err = np.linalg.norm(curve.derivative(s, 3) - ref, axis=1)
    assert np.all(err <= 1e-6 * size + 1e-12 * size.max())


def test_scalar_and_array_shapes():
    curve = NurbsCurve(np.arange(12.0).reshape(6, 2) ** 1.5, np.linspace(1, 2, 6), degree=3)
    assert curve.evaluate(0.5).shape == (2,)
    assert curve.evaluate([0.1, 0.5, 0.9]).shape == (3, 2)
    assert curve.derivative(0.5, 2).shape == (2,)
    assert isinstance(curve.curvature(0.5), float)
    assert curve.curvature(np.linspace(0, 1, 7)).shape == (7,)
    np.testing.assert_allclose(curve.evaluate(0.0), curve.control_points[0], atol=1e-12)
    np.testing.assert_allclose(curve.evaluate(1.0), curve.control_points[-1], atol=1e-12)


def full_circle(radius: float, center: np.ndarray) -> NurbsCurve:
    """The standard 9-point rational quadratic circle (four quarter arcs)."""
    w = math.sqrt(0.5)
    square = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0)]
    points = center + radius * np.array(square, dtype=float)
    weights = [1, w, 1, w, 1, w, 1, w, 1]
    knots = [0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1]
    return NurbsCurve(points, weights, degree=2, knots=knots)


@SETTINGS
@given(
    radius=st.floats(0.5, 5000.0),
    cx=st.floats(-1e4, 1e4),
    cy=st.floats(-1e4, 1e4),
    s0=st.floats(0.0, 1.0),
    s1=st.floats(0.0, 1.0),
)
def test_rational_circle_is_exact(radius, cx, cy, s0, s1):
    center = np.array([cx, cy])
    circle = full_circle(radius, center)
    s = np.linspace(0.0, 1.0, 101)
    # Exact up to rounding, which scales with the coordinates' size relative to the radius.
    offset = 1.0 + float(np.abs(center).max()) / radius
    np.testing.assert_allclose(
        np.linalg.norm(circle.evaluate(s) - center, axis=1), radius, rtol=1e-14 * offset
    )
    np.testing.assert_allclose(circle.curvature(s), 1.0 / radius, rtol=1e-12 * offset)
    assert circle.length() == pytest.approx(2.0 * math.pi * radius, rel=1e-9)
    lo, hi = min(s0, s1), max(s0, s1)
    # The arc between two parameters: its angle from the evaluated end points.
    pts = circle.evaluate(np.linspace(lo, hi, 65)) - center
    angle = np.sum(np.abs(np.diff(np.unwrap(np.arctan2(pts[:, 1], pts[:, 0])))))
    assert circle.length(lo, hi) == pytest.approx(radius * angle, rel=1e-9, abs=1e-9 * radius)


def test_tilted_3d_circle_has_constant_curvature():
    circle2 = full_circle(250.0, np.zeros(2))
    rot = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))[0]
    pts3 = np.column_stack([circle2.control_points, np.zeros(9)]) @ rot.T + [10.0, -20.0, 5.0]
    circle3 = NurbsCurve(pts3, circle2.weights, 2, circle2.knots)
    s = np.linspace(0.0, 1.0, 57)
    np.testing.assert_allclose(circle3.curvature(s), 1.0 / 250.0, rtol=1e-9)
    assert circle3.length(0.0, 0.25) == pytest.approx(math.pi * 250.0 / 2.0, rel=1e-10)


@settings(max_examples=20, deadline=None)
@given(curve=rational_curves(), a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0))
def test_length_matches_adaptive_quad(curve: NurbsCurve, a: float, b: float):
    lo, hi = min(a, b), max(a, b)
    breaks = [k for k in np.unique(curve.knots) if lo < k < hi]
    ref, _ = integrate.quad(
        lambda u: float(np.linalg.norm(curve.derivative(u))),
        lo,
        hi,
        points=breaks or None,
        epsabs=0.0,
        epsrel=1e-12,
        limit=400,
    )
    assert curve.length(lo, hi) == pytest.approx(ref, rel=1e-8, abs=1e-9)


def test_length_of_polyline_degree_one_is_exact():
    points = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0], [-5.0, 10.0]])
    curve = NurbsCurve(points, degree=1, knots=[0, 0, 0.2, 0.7, 1, 1])
    assert curve.length() == pytest.approx(5.0 + 6.0 + 8.0, rel=1e-13)


def test_length_is_additive_and_parameter_at_length_inverts_it():
    rng = np.random.default_rng(11)
    curve = NurbsCurve(rng.uniform(-50, 50, (9, 2)), rng.uniform(0.3, 3.0, 9), degree=4)
    total = curve.length()
    assert curve.length(0.0, 0.37) + curve.length(0.37, 1.0) == pytest.approx(total, rel=1e-12)
    assert curve.length(0.4, 0.4) == 0.0
    for fraction in (0.0, 0.1, 0.5, 0.93, 1.0):
        s = curve.parameter_at_length(fraction * total)
        assert curve.length(0.0, s) == pytest.approx(fraction * total, rel=1e-8, abs=1e-9)
    assert curve.parameter_at_length(2 * total) == 1.0
    assert curve.parameter_at_length(-1.0) == 0.0


def test_clamped_uniform_knots():
    np.testing.assert_allclose(
        clamped_uniform_knots(7, 3), [0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1], atol=0
    )
    np.testing.assert_array_equal(clamped_uniform_knots(3, 2), [0, 0, 0, 1, 1, 1])


def test_cusp_length_and_curvature():
    # A triple control point makes C'(0.5) = 0: an L-shaped path of two straight legs.
    points = np.array([[0, 0], [10, 0], [10, 0], [10, 0], [10, 10]], dtype=float)
    curve = NurbsCurve(points, [1, 2, 1, 0.5, 1], 3, [0, 0, 0, 0, 0.5, 1, 1, 1, 1])
    assert curve.length() == pytest.approx(20.0, rel=1e-12)
    assert curve.length(0.0, 0.5) == pytest.approx(10.0, rel=1e-12)
    assert curve.curvature(0.5) == math.inf
    np.testing.assert_allclose(curve.curvature([0.2, 0.8]), 0.0, atol=1e-12)


def test_length_of_a_short_span_far_from_the_origin_stops_at_the_rounding_noise(monkeypatch):
    # A piece a planner cut left: its first span is 8e-5 wide and 1e-4 m long, 2.4 km from the
    # origin, where |C'| is good to ~1e-9 only. The halving never met the 1e-10 budget and
    # doubled its intervals each round until a campaign worker ran out of memory.
    points = [[1353.5882330805525, 1945.5653673417776], [1353.5882827543785, 1945.565403743215],
              [1354.2059953329556, 1946.0180692365388], [1354.8242378780626, 1946.4713986040692],
              [1355.4428515688228, 1946.925263702581]]  # fmt: skip
    knots = [0.0, 0.0, 0.0, 0.0, 8.041576459799348e-05, 1.0, 1.0, 1.0, 1.0]
    curve = NurbsCurve(np.array(points), None, 3, knots)
    nodes = 0
    gauss = NurbsCurve._gauss

    def counted(self, a, b):
        nonlocal nodes
        nodes += 10 * len(a)
        assert nodes < 1_000_000, "the quadrature keeps halving"  # fail, don't eat the memory
        return gauss(self, a, b)

    monkeypatch.setattr(NurbsCurve, "_gauss", counted)
    length = curve.length()

    def speed(s):
        d = curve.derivative(s, 1).reshape(-1)
        return float(d @ d) ** 0.5

    u = knots[4]
    first, _ = integrate.quad(speed, 0.0, u, epsabs=0, epsrel=1e-9, limit=200)
    rest, _ = integrate.quad(speed, u, 1.0, epsabs=0, epsrel=1e-12)
    assert length == pytest.approx(first + rest, rel=1e-9)
    assert curve.length(0.0, u) == pytest.approx(first, rel=1e-6)
