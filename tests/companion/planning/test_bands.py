"""Direction bands and the Dubins way back (companion.planning.bands)."""

from __future__ import annotations

import numpy as np

from companion.planning.bands import dubins_points, resolution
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
