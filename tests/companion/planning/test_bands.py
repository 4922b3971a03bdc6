"""Direction bands and the Dubins way back (companion.planning.bands)."""

from __future__ import annotations

import numpy as np

from companion.planning.bands import START_M, _short_start, band_curve, dubins_points, resolution
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import Intruders, PlanningLimits


def test_dubins_points_reach_the_end_pose_at_the_step_and_radius():
    for p1, psi1 in (((500.0, 0.0), 0.0), ((0.0, 500.0), np.pi / 2), ((-300.0, 50.0), np.pi)):
        pts = dubins_points(np.zeros(2), 0.0, np.array(p1), psi1, 100.0, 2.0)
        step = np.linalg.norm(np.diff(pts[:-1], axis=0), axis=1)
        assert np.allclose(step, 2.0, atol=1e-3) and np.allclose(pts[-1], p1)
        d = pts[-2] - pts[-3]
        assert abs((np.arctan2(d[1], d[0]) - psi1 + np.pi) % (2 * np.pi) - np.pi) < 0.05
        # curvature from three points never above 1 / radius (plus discretisation)
        a, b, c = pts[:-3], pts[1:-2], pts[2:-1]
        cross = np.abs((b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0])
        kappa = 2 * cross / np.prod([np.linalg.norm(x, axis=1) for x in (b - a, c - b, c - a)], 0)
        assert kappa.max() < 1.02 / 100.0


def test_head_on_resolves_with_a_right_turn_and_a_blocked_sky_with_the_least_bad_track():
    lim = PlanningLimits()
    head_on = Intruders(np.array([[800.0, 0.0]]), np.array([[-23.0, 0.0]]), np.array([75.0]))
    track, hold, free = resolution(np.zeros(2), 0.0, head_on, lim, 30.0)
    assert free and 0.0 < track < np.pi / 2  # right of the current course (north)
    assert hold > 0.0
    ring = np.array([[300.0 * np.cos(a), 300.0 * np.sin(a)] for a in np.linspace(0, 6.2, 24)])
    boxed = Intruders(ring, -ring / 300.0 * 20.0, np.full(24, 75.0))  # all closing in on us
    _, _, free = resolution(np.zeros(2), 0.0, boxed, lim, 30.0)
    assert not free


def test_the_bands_curve_keeps_a_short_start_and_the_cut_continuous():
    # a long tail with few control points: its third control point lies hundreds of metres on
    tail = NurbsCurve(np.array([[0.0, 0], [300, 0], [600, 0], [900, 0], [1200, 0], [1500, 0],
                                [1800, 0]]), np.ones(7), 3)  # fmt: skip
    short = _short_start(tail, START_M)
    cp = np.asarray(short.control_points)
    assert np.linalg.norm(cp[2] - cp[0]) <= START_M < np.linalg.norm(tail.control_points[2])
    s = np.linspace(0, 1, 50)
    assert np.allclose(short.evaluate(s), tail.evaluate(s), atol=1e-9)
    lim = PlanningLimits()
    head_on = Intruders(np.array([[800.0, 0.0]]), np.array([[-23.0, 0.0]]), np.array([75.0]))
    track, hold, _ = resolution(np.zeros(2), 0.0, head_on, lim, 30.0)
    curve = band_curve(tail, track, hold, np.array([3000.0, 0.0]), 0.0, lim, head_on)
    assert curve is not None
    # position, first and second derivative continuous at the cut
    assert np.allclose(curve.evaluate(0.0), tail.evaluate(0.0), atol=1e-9)
    for k in (1, 2):
        assert np.allclose(curve.derivative(0.0, k), tail.derivative(0.0, k), atol=1e-6)
    # it turns off the head-on within the first 100 m, and keeps clear of the intruder
    pts = curve.evaluate(np.linspace(0, 1, 2000))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    assert abs(pts[np.searchsorted(arc, 100.0), 1]) > 1.0
    t = arc / lim.airspeed_m_s
    sep = np.linalg.norm(pts - (head_on.pos_m[0] + t[:, None] * head_on.vel_m_s[0]), axis=1)
    assert sep[t <= 30.0].min() >= 75.0


def test_compiled_clearances_are_numpys_min_of_the_norm_bit_for_bit():
    from companion.planning.bands import _clearances

    rng = np.random.default_rng(8)
    for case in range(200):
        a, t, i = (int(x) for x in rng.integers(1, 12, size=3))
        own = rng.normal(size=(a, t, 2)) * 10.0 ** rng.uniform(-3, 4)
        q = rng.normal(size=(t, i, 2)) * 10.0 ** rng.uniform(-3, 4)
        radius = rng.uniform(0.0, 100.0, size=i)
        if case % 10 == 0:
            q[rng.integers(0, t), rng.integers(0, i), 0] = np.nan
        want = (np.linalg.norm(own[:, :, None, :] - q[None], axis=-1) - radius).min(axis=(1, 2))
        np.testing.assert_array_equal(_clearances(own, q, radius), want)
