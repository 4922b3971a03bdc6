"""Direction bands and the Dubins way back (companion.planning.bands)."""

from __future__ import annotations

import math

import numpy as np

from companion.planning.bands import (
    START_M,
    _own_paths,
    _short_start,
    band_curve,
    dubins_points,
    resolution,
)
from companion.planning.nurbs import NurbsCurve
from companion.planning.problem import Intruders, PlanningLimits
from mission.zones import ZoneSet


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


def test_a_zone_on_the_right_turns_the_head_on_resolution_left():
    lim = PlanningLimits()
    head_on = Intruders(np.array([[800.0, 0.0]]), np.array([[-23.0, 0.0]]), np.array([75.0]))
    clear = lim.zone_hard_clearance_m
    right, hold_r, _ = resolution(np.zeros(2), 0.0, head_on, lim, 30.0)
    # a zone whose edge lies 100 m east of the course, from 100 m to 500 m on
    wall = ZoneSet.from_specs([("polygon", [(100, 100), (500, 100), (500, 400), (100, 400)])])
    track, hold, free = resolution(np.zeros(2), 0.0, head_on, lim, 30.0, wall, clear)
    assert free and -np.pi / 2 < track < 0.0  # left of north: the right is walled off
    # the track it holds keeps the clearance; the right turn it would have taken did not
    v, omega = lim.airspeed_m_s, lim.airspeed_m_s * lim.kappa_plan_per_m
    t = np.arange(0.0, 30.0 + 1e-9, 0.25)
    for trk, h, ok in ((track, hold, True), (right, hold_r, False)):
        own = _own_paths(np.zeros(2), 0.0, np.array([trk]), v, omega, t)[0][t <= h]
        assert (wall.signed_distance(own).min() >= clear) == ok
    # a zone out of reach of the look-ahead changes nothing
    far = ZoneSet.from_specs([("circle", 0.0, 5000.0, 100.0)])
    assert resolution(np.zeros(2), 0.0, head_on, lim, 30.0, far, clear) == (right, hold_r, True)


def test_when_every_track_that_keeps_off_the_zones_conflicts_the_least_bad_of_them():
    lim = PlanningLimits()
    ring = np.array([[300.0 * np.cos(a), 300.0 * np.sin(a)] for a in np.linspace(0, 6.2, 24)])
    boxed = Intruders(ring, -ring / 300.0 * 20.0, np.full(24, 75.0))
    least_bad, _, _ = resolution(np.zeros(2), 0.0, boxed, lim, 30.0)
    assert np.sin(least_bad) > 0.0  # a turn to the right, then
    # a zone 15 m to the right, closer than the clearance: no track may close in on it
    east = ZoneSet.from_specs([("polygon", [(-600, 15), (600, 15), (600, 700), (-600, 700)])])
    track, _, free = resolution(np.zeros(2), 0.0, boxed, lim, 30.0, east, 25.0)
    assert not free and np.sin(track) <= 0.0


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


def test_fused_track_margins_are_the_paths_clearances_bit_for_bit():
    from companion.planning.bands import (
        BAND_STEP_DEG,
        TIME_STEP_S,
        _clearances,
        _own_paths,
        _track_margins,
    )

    rng = np.random.default_rng(9)
    delta = np.radians(np.arange(-180.0, 180.0 + 1e-9, BAND_STEP_DEG))
    t = np.arange(0.0, 30.0 + 1e-9, TIME_STEP_S)
    for _ in range(100):
        v = float(rng.uniform(15.0, 45.0))
        omega = v / float(rng.uniform(90.0, 300.0))
        p0, psi0 = rng.normal(size=2) * 1000.0, float(rng.uniform(-np.pi, np.pi))
        n = int(rng.integers(1, 20))
        q = (rng.normal(size=(n, 2)) * 800.0)[None] + t[:, None, None] * rng.normal(size=(n, 2))
        radius = rng.uniform(50.0, 100.0, n)
        want = _clearances(_own_paths(p0, psi0, delta, v, omega, t), q, radius)
        got = _track_margins(float(p0[0]), float(p0[1]), psi0, delta, v, omega, t, q, radius)
        np.testing.assert_array_equal(got, want)


# The numpy forms the compiled Dubins and band points are held to (the code they replaced).


# The compiled kernels call the C library's sin, cos and atan2 per element; numpy's own loops
# are vectorised on some CPUs and can differ from libm in the last bit (on an AVX-512 AMD EPYC
# np.arctan2 did for 8 % of random arguments), so the numpy forms below use the library's
# functions element by element.
_sin = np.vectorize(math.sin, otypes=[float])
_cos = np.vectorize(math.cos, otypes=[float])
_atan2 = np.vectorize(math.atan2, otypes=[float])


def _ref_dubins_points(
    p0: np.ndarray, psi0: float, p1: np.ndarray, psi1: float, r: float, step_m: float
) -> np.ndarray | None:
    """The numpy form :func:`dubins_points` is held to."""
    best = None
    for s0 in (1.0, -1.0):  # +1: right turn (clockwise seen from above)
        for s1 in (1.0, -1.0):
            c0 = p0 + s0 * r * np.array([-_sin(psi0), _cos(psi0)])
            c1 = p1 + s1 * r * np.array([-_sin(psi1), _cos(psi1)])
            dc = c1 - c0
            dist = float(np.hypot(*dc))
            if s0 == s1:
                if dist < 1e-9:
                    continue
                heading = float(_atan2(dc[1], dc[0]))
                length = dist
            else:
                if dist < 2.0 * r:
                    continue
                length = float(np.sqrt(dist * dist - 4.0 * r * r))
                heading = float(_atan2(dc[1], dc[0])) + s0 * _atan2(2.0 * r, length)
            a0 = (s0 * (heading - psi0)) % (2.0 * np.pi)
            a1 = (s1 * (psi1 - heading)) % (2.0 * np.pi)
            total = r * (a0 + a1) + length
            if best is None or total < best[0]:
                best = (total, s0, a0, heading, length, s1, a1)
    if best is None:
        return None
    total, s0, a0, heading, length, s1, a1 = best
    d = np.arange(0.0, total + 1e-9, step_m)
    c0 = p0 + s0 * r * np.array([-_sin(psi0), _cos(psi0)])
    c1 = p1 + s1 * r * np.array([-_sin(psi1), _cos(psi1)])
    q0 = c0 + s0 * r * np.array([_sin(heading), -_cos(heading)])
    # the first turn, the straight, the last turn: each sample on the part its distance is in
    psi_a = psi0 + s0 * d / r
    turn0 = c0 + s0 * r * np.column_stack([_sin(psi_a), -_cos(psi_a)])
    straight = q0 + (d - r * a0)[:, None] * np.array([_cos(heading), _sin(heading)])
    psi_b = psi1 - s1 * (total - d) / r
    turn1 = c1 + s1 * r * np.column_stack([_sin(psi_b), -_cos(psi_b)])
    part = np.where(d <= r * a0, 0, np.where(d <= r * a0 + length, 1, 2))[:, None]
    out = np.where(part == 0, turn0, np.where(part == 1, straight, turn1))
    return np.vstack([out, np.asarray(p1, dtype=float)[None, :]])


def _ref_band_points(cp, track, hold_s, aim, yaw_goal, r, v, dt):
    """The numpy form ``_band_points`` is held to."""
    omega = v / r
    tan0 = cp[2] - cp[1]
    psi0 = float(_atan2(tan0[1], tan0[0]))
    steps, t = 0, 0.0
    while t < hold_s:  # as many steps of dt as it takes to pass hold_s
        t += dt
        steps += 1
    err = (track - psi0 + np.pi) % (2.0 * np.pi) - np.pi  # the turn onto the track, at omega
    k = np.arange(1, steps + 1)
    psi = psi0 + np.sign(err) * np.minimum(k * omega * dt, abs(err))
    step = v * dt * np.column_stack([_cos(psi), _sin(psi)])
    pts = np.vstack([cp[2][None, :], cp[2] + np.cumsum(step, axis=0)])
    end_psi = float(psi[-1]) if steps else psi0
    way = _ref_dubins_points(pts[-1], end_psi, aim, float(yaw_goal), r, v * dt)
    if way is None:
        return None
    return np.vstack([pts, way[1:]])


def test_compiled_dubins_and_band_points_are_the_numpy_forms_bit_for_bit():
    from companion.planning.bands import _band_points

    rng = np.random.default_rng(10)
    for _ in range(3000):
        p0 = rng.normal(size=2) * 500.0
        p1 = rng.normal(size=2) * 500.0 * rng.choice([0.01, 1.0])
        psi0, psi1 = (float(x) for x in rng.uniform(-np.pi, np.pi, 2))
        r, step = float(rng.uniform(50.0, 300.0)), float(rng.uniform(1.0, 10.0))
        want = _ref_dubins_points(p0, psi0, p1, psi1, r, step)
        got = dubins_points(p0, psi0, p1, psi1, r, step)
        assert (got is None) == (want is None)
        if want is not None:
            np.testing.assert_array_equal(got, want)
    for _ in range(1000):
        cp = np.cumsum(rng.normal(size=(3, 2)) * 20.0, axis=0)
        args = (float(rng.uniform(-4.0, 4.0)), float(rng.choice([0.0, 2.0, 7.3, 30.0])))
        aim, yaw = rng.normal(size=2) * 1500.0, float(rng.uniform(-np.pi, np.pi))
        r, v = float(rng.uniform(100.0, 300.0)), float(rng.uniform(15.0, 45.0))
        want = _ref_band_points(cp, *args, aim, yaw, r, v, 0.25)
        got = _band_points(cp, *args, aim, yaw, r, v, 0.25)
        assert (got is None) == (want is None)
        if want is not None:
            np.testing.assert_array_equal(got, want)
