"""NurbsCurve.split, closest_parameter and the end-orientation construction."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from companion.planning import NurbsCurve
from companion.planning.nurbs import end_orientation_points, oriented_control_points


@st.composite
def curves(draw, min_degree: int = 1, max_degree: int = 5) -> NurbsCurve:
    p = draw(st.integers(min_degree, max_degree))
    n = draw(st.integers(p + 1, p + 7))
    dim = draw(st.sampled_from([2, 3]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    points = rng.uniform(-500.0, 500.0, (n, dim))
    weights = rng.uniform(0.2, 5.0, n)
    knots = None
    if draw(st.booleans()):
        interior = np.sort(rng.uniform(0.05, 0.95, n - p - 1))
        knots = np.concatenate([np.zeros(p + 1), interior, np.ones(p + 1)])
    return NurbsCurve(points, weights, p, knots)


def assert_close_vectors(ours: np.ndarray, ref: np.ndarray, rel: float) -> None:
    size = np.linalg.norm(ref, axis=-1)
    err = np.linalg.norm(ours - ref, axis=-1)
    assert np.all(err <= rel * size + rel * 1e-3 * size.max()), float(np.max(err))


# ---------------------------------------------------------------------------------------- split
@settings(max_examples=40, deadline=None)
@given(
    curve=curves(),
    s=st.one_of(st.floats(0.01, 0.99), st.sampled_from([0.25, 1 / 3, 0.5, 2 / 3, 0.75])),
)
def test_split_reproduces_the_curve(curve: NurbsCurve, s: float):
    # a split a hair's breadth from a knot leaves a sliver span (width < 1e-6) whose rescaled
    # derivatives lose digits to cancellation: the chain-rule tolerances below do not apply
    gap = np.abs(curve.knots - s)
    assume(np.all((gap == 0.0) | (gap > 1e-6)))
    a, b = curve.split(s)
    assert a.degree == b.degree == curve.degree
    assert a.n_ctrl + b.n_ctrl == curve.n_ctrl + curve.degree + 1 - _multiplicity(curve, s)
    t = np.linspace(0.0, 1.0, 23)
    # If s is a knot the curve may be only C^(p-1) there: a's end has the left-hand derivatives,
    # while the original (like b's start) reports the right-hand ones. Compare a on [0, 1) then.
    t_a = t[:-1] if _multiplicity(curve, s) else t
    scale = float(np.abs(curve.control_points).max())
    for half, tt, u0, du in ((a, t_a, 0.0, s), (b, t, s, 1.0 - s)):
        u = u0 + du * tt
        c0, c1, c2 = curve.derivatives(u, 2)
        h0, h1, h2 = half.derivatives(tt, 2)
        np.testing.assert_allclose(h0, c0, rtol=0, atol=1e-9 * scale)
        assert_close_vectors(h1, du * c1, 1e-8)  # chain rule: d/dt = (ds/dt) d/ds
        assert_close_vectors(h2, du**2 * c2, 1e-7)
        floor = np.linalg.norm(c2, axis=1) / np.linalg.norm(c1, axis=1) ** 2
        kappa = curve.curvature(u)
        assert np.all(np.abs(half.curvature(tt) - kappa) <= 1e-6 * kappa + 1e-9 * floor)
    np.testing.assert_allclose(a.evaluate(t), curve.evaluate(s * t), rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(a.evaluate(1.0), b.evaluate(0.0), atol=1e-9 * scale)
    total = curve.length()
    assert a.length() + b.length() == pytest.approx(total, rel=1e-9)


def _multiplicity(curve: NurbsCurve, s: float) -> int:
    return int(np.count_nonzero(curve.knots == s))


def test_split_at_an_existing_knot_and_twice():
    rng = np.random.default_rng(5)
    curve = NurbsCurve(rng.uniform(-10, 10, (8, 2)), rng.uniform(0.5, 2, 8), degree=3)
    knot = float(curve.knots[5])  # an interior knot of the uniform vector
    a, b = curve.split(knot)
    assert a.n_ctrl + b.n_ctrl == curve.n_ctrl + 3  # inserted twice, one point shared
    t = np.linspace(0, 1, 11)
    np.testing.assert_allclose(a.evaluate(t), curve.evaluate(knot * t), atol=1e-12)
    np.testing.assert_allclose(b.evaluate(t), curve.evaluate(knot + (1 - knot) * t), atol=1e-12)
    # Splitting a piece again composes the reparametrisations.
    c, _ = b.split(0.5)
    np.testing.assert_allclose(
        c.evaluate(t), curve.evaluate(knot + (1 - knot) * 0.5 * t), atol=1e-12
    )
    for piece in (a, b, c):
        assert piece.knots[0] == 0.0 and piece.knots[-1] == 1.0


def test_split_keeps_weights_of_a_circle():
    w = math.sqrt(0.5)
    quarter = NurbsCurve([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], [1.0, w, 1.0], degree=2)
    a, b = quarter.split(0.3)
    for half in (a, b):
        t = np.linspace(0, 1, 9)
        np.testing.assert_allclose(np.linalg.norm(half.evaluate(t), axis=1), 1.0, rtol=1e-14)
        np.testing.assert_allclose(half.curvature(t), 1.0, rtol=1e-12)
    assert a.length() + b.length() == pytest.approx(math.pi / 2.0, rel=1e-12)


# ----------------------------------------------------------------------------------- projection
def brute_force_distance(curve: NurbsCurve, q: np.ndarray) -> float:
    s = np.linspace(0.0, 1.0, 40001)
    return float(np.min(np.linalg.norm(curve.evaluate(s) - q, axis=1)))


@settings(max_examples=30, deadline=None)
@given(curve=curves(min_degree=2), seed=st.integers(0, 2**16))
def test_closest_parameter_beats_brute_force(curve: NurbsCurve, seed: int):
    q = np.random.default_rng(seed).uniform(-700.0, 700.0, curve.dimension)
    s = curve.closest_parameter(q)
    assert 0.0 <= s <= 1.0
    dist = float(np.linalg.norm(curve.evaluate(s) - q))
    assert dist <= brute_force_distance(curve, q) + 1e-9 * 500.0
    if 0.0 < s < 1.0:  # an interior minimum is a stationary point of the distance
        c, d1 = curve.derivatives(s, 1)
        assert abs(np.dot(d1, c - q)) <= 1e-6 * np.linalg.norm(d1) * max(dist, 1.0)


def test_closest_parameter_is_exact_at_the_ends_and_on_the_curve():
    rng = np.random.default_rng(2)
    curve = NurbsCurve(np.cumsum(rng.uniform(5, 20, (7, 2)), axis=0), rng.uniform(0.5, 2, 7))
    start, end = curve.evaluate(0.0), curve.evaluate(1.0)
    t0 = curve.derivative(0.0) / np.linalg.norm(curve.derivative(0.0))
    t1 = curve.derivative(1.0) / np.linalg.norm(curve.derivative(1.0))
    assert curve.closest_parameter(start - 50.0 * t0) == 0.0
    assert curve.closest_parameter(end + 50.0 * t1) == 1.0
    for s in (0.013, 0.4, 0.77, 0.999):
        assert curve.closest_parameter(curve.evaluate(s)) == pytest.approx(s, abs=1e-10)
        normal = np.array([-curve.derivative(s)[1], curve.derivative(s)[0]])
        off = curve.evaluate(s) + 0.5 * normal / np.linalg.norm(normal)
        assert curve.closest_parameter(off) == pytest.approx(s, abs=1e-8)


def test_closest_parameter_hint_keeps_the_local_branch():
    # A hairpin: out along y = 0, back along y = 10. A point at y = 5.5 is nearer the return leg.
    points = [[0, 0], [100, 0], [200, 0], [230, 5], [200, 10], [100, 10], [0, 10]]
    curve = NurbsCurve(np.array(points, dtype=float), degree=3)
    q = np.array([60.0, 5.5])
    s_global = curve.closest_parameter(q)
    s_local = curve.closest_parameter(q, s_hint=0.1, window=0.2)
    assert curve.evaluate(s_global)[1] > 9.0
    assert curve.evaluate(s_local)[1] < 1.0
    assert 0.0 <= s_local <= 0.3


# ---------------------------------------------------------------------------- end orientation
@settings(max_examples=40, deadline=None)
@given(
    yaw0=st.floats(-math.pi, math.pi),
    yaw1=st.floats(-math.pi, math.pi),
    lam0=st.floats(1.0, 300.0),
    lam1=st.floats(1.0, 300.0),
    degree=st.integers(3, 7),
    seed=st.integers(0, 2**16),
)
def test_end_orientation_sets_the_yaw(yaw0, yaw1, lam0, lam1, degree, seed):
    rng = np.random.default_rng(seed)
    start, goal = rng.uniform(-1000, 1000, 2), rng.uniform(-1000, 1000, 2)
    interior = rng.uniform(-1000, 1000, (rng.integers(max(0, degree - 5), 4), 2))
    points = oriented_control_points(start, yaw0, goal, yaw1, interior, lam0, lam1)
    assert points.shape == (interior.shape[0] + 6, 2)
    curve = NurbsCurve(points, rng.uniform(0.3, 3.0, points.shape[0]), degree=degree)
    np.testing.assert_allclose(curve.evaluate(0.0), start, atol=1e-9)
    np.testing.assert_allclose(curve.evaluate(1.0), goal, atol=1e-9)
    for s, yaw in ((0.0, yaw0), (1.0, yaw1)):
        d1 = curve.derivative(s)
        # (north, east) plane: yaw = atan2(east, north), clockwise from north.
        assert math.remainder(math.atan2(d1[1], d1[0]) - yaw, 2 * math.pi) == pytest.approx(
            0.0, abs=1e-9
        )
        # Collinear triples: the curvature vanishes at both ends.
        d2 = curve.derivative(s, 2)
        assert curve.curvature(s) <= 1e-9 * np.linalg.norm(d2) / np.linalg.norm(d1) ** 2


def test_end_orientation_points_layout_and_batch():
    p0 = np.array([10.0, 20.0])
    pts = end_orientation_points(p0, math.pi / 2, 30.0)  # due east
    np.testing.assert_allclose(pts, [[10, 20], [10, 40], [10, 50]], atol=1e-12)
    goal = end_orientation_points(p0, 0.0, 30.0, end="goal")  # arriving northbound
    np.testing.assert_allclose(goal, [[-20, 20], [-10, 20], [10, 20]], atol=1e-12)
    lam = np.array([1.0, 2.0, 3.0])
    batch = end_orientation_points(p0, 0.3, lam)
    assert batch.shape == (3, 3, 2)
    np.testing.assert_allclose(batch[2], end_orientation_points(p0, 0.3, 3.0))
    interior = np.zeros((3, 4, 2))
    full = oriented_control_points(p0, 0.3, p0 + 100, -1.0, interior, lam, 2.0)
    assert full.shape == (3, 10, 2)
    np.testing.assert_allclose(full[1, :3], end_orientation_points(p0, 0.3, 2.0))


def test_end_orientation_3d_pitch():
    pts = end_orientation_points([0.0, 0.0, -100.0], 0.0, 30.0, pitch_rad=math.radians(30))
    d = pts[2] - pts[0]
    assert d[2] == pytest.approx(-30.0 * 0.5)  # climbing: down decreases
    assert d[0] == pytest.approx(30.0 * math.cos(math.radians(30)))
    assert d[1] == pytest.approx(0.0, abs=1e-12)


def test_split_next_to_a_knot_keeps_valid_knot_vectors():
    rng = np.random.default_rng(8)
    curve = NurbsCurve(rng.uniform(-100, 100, (9, 2)), rng.uniform(0.5, 2, 9), degree=3)
    t = np.linspace(0.0, 1.0, 7)
    for knot in np.unique(curve.knots)[1:-1]:
        for s in (np.nextafter(knot, 0.0), np.nextafter(knot, 1.0)):
            a, b = curve.split(float(s))
            np.testing.assert_allclose(a.evaluate(t), curve.evaluate(s * t), atol=1e-9)
            np.testing.assert_allclose(b.evaluate(t), curve.evaluate(s + (1 - s) * t), atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(curve=curves(), s=st.floats(0.01, 0.99))
def test_insert_knot_keeps_the_curve_and_adds_one_control_point(curve: NurbsCurve, s: float):
    assume(_multiplicity(curve, s) < curve.degree)
    refined = curve.insert_knot(s)
    assert refined.n_ctrl == curve.n_ctrl + 1 and refined.degree == curve.degree
    assert np.count_nonzero(refined.knots == s) == _multiplicity(curve, s) + 1
    t = np.linspace(0.0, 1.0, 41)
    scale = float(np.abs(curve.control_points).max())
    np.testing.assert_allclose(refined.evaluate(t), curve.evaluate(t), rtol=0, atol=1e-9 * scale)
    for k in (1, 2):
        assert_close_vectors(refined.derivative(t, k), curve.derivative(t, k), 1e-7)


def test_insert_knot_refuses_a_full_knot_and_the_ends():
    c = NurbsCurve(np.array([[0.0, 0], [1, 1], [2, 0], [3, 1], [4, 0]]), np.ones(5), 2)
    full = c.insert_knot(0.5).insert_knot(0.5)
    with pytest.raises(ValueError, match="multiplicity"):
        full.insert_knot(0.5)
    for u in (0.0, 1.0):
        with pytest.raises(ValueError, match="strictly inside"):
            c.insert_knot(u)
