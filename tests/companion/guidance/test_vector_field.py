"""Vector-field guidance: field properties and convergence with a Dubins aircraft."""

from __future__ import annotations

import numpy as np

from companion.guidance.vector_field import (
    GuidanceParams,
    PathTable,
    guidance_command,
    vector_field,
)
from companion.sim.dubins import DubinsParams, DubinsState, dubins_step


def _circle(radius, n=4000, turns=1.0):
    a = np.linspace(0.0, 2 * np.pi * turns, n)
    pts = radius * np.stack([np.cos(a), np.sin(a)], axis=1)
    tan = np.stack([-np.sin(a), np.cos(a)], axis=1)
    return PathTable.from_points(pts, tan)


def _fly(table, state, params, seconds, dt=0.02):
    dp = DubinsParams(params.airspeed_m_s, params.kappa_max_per_m)
    hint, dists = None, []
    for _ in range(int(seconds / dt)):
        cmd = guidance_command(table, state.position_m, state.course_rad, params, hint)
        hint = cmd.index
        dists.append(cmd.distance_m)
        state = dubins_step(state, cmd.turn_rate_rad_s, dt, dp)
    return state, np.array(dists)


def test_field_has_constant_norm_and_points_at_curve_far_away():
    table = PathTable.from_points(np.array([[0.0, 0.0], [1000.0, 0.0]]))
    params = GuidanceParams(airspeed_m_s=23.0)
    rng = np.random.default_rng(1)
    for p in rng.uniform(-500, 900, (50, 2)):
        phi, dist, _, _ = vector_field(table, p, params)
        assert np.isclose(np.linalg.norm(phi), 23.0)
    phi, dist, _, _ = vector_field(table, np.array([500.0, 1e6]), params)
    assert np.isclose(dist, 1e6) and phi[1] < -22.9  # almost straight towards the line
    phi, dist, _, _ = vector_field(table, np.array([500.0, 0.0]), params)
    assert np.allclose(phi, [23.0, 0.0])  # on the curve: pure circulation


def test_converges_onto_a_circle_within_turn_limit():
    params = GuidanceParams(airspeed_m_s=23.0, kappa_max_per_m=1 / 100)
    table = _circle(300.0, turns=3.0)
    # start 150 m outside, heading roughly along
    state = DubinsState(450.0, 0.0, np.pi / 2)
    state, dists = _fly(table, state, params, 120.0)
    assert dists[0] > 140
    assert np.max(dists[-1000:]) < 1.0  # settled to sub-metre on a 300 m circle


def test_tracks_straight_line_from_offset_and_opposite_heading():
    params = GuidanceParams()
    table = PathTable.from_points(np.array([[0.0, 0.0], [6000.0, 0.0]]))
    state = DubinsState(0.0, 300.0, np.pi)  # facing away from the line's direction
    state, dists = _fly(table, state, params, 150.0)
    assert np.max(dists[-500:]) < 0.5
    assert abs(state.course_rad) < 0.02


def test_open_end_fades_circulation():
    params = GuidanceParams(fade_m=100.0)
    table = PathTable.from_points(np.array([[0.0, 0.0], [1000.0, 0.0]]))
    phi, _, _, _ = vector_field(table, np.array([1000.0, -50.0]), params)
    assert abs(phi[0]) < 1e-9 and phi[1] > 22.9  # at the end: straight to the end point
    phi, _, _, _ = vector_field(table, np.array([950.0, 0.0]), params)
    assert phi[0] > 0  # halfway into the fade: still moving along


def test_scalar_near_window_search_gives_the_same_bits_as_the_array_search():
    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 3.0 * np.pi, 800)
    table = PathTable.from_points(np.column_stack([300 * np.cos(s) + 100 * s, 300 * np.sin(s)]))
    for _ in range(2000):
        j = int(rng.integers(0, 780))
        q = table.points_m[j] + rng.normal(size=2) * rng.choice([0.1, 5.0, 50.0])
        lo, hi = j, j + 12
        k, f, c = table._argmin(q, lo, hi)
        ks, fs, cx, cy = table._argmin_scalar(float(q[0]), float(q[1]), lo, hi)
        assert (ks, fs, cx, cy) == (lo + k, float(f[k]), float(c[k, 0]), float(c[k, 1]))


def test_scalar_tangent_and_angles_give_numpys_bits():
    """The closest point's tangent and the field's angles run on floats; they must keep the
    bits numpy gave on (2,) arrays and scalars (the campaign's seeded flights repeat)."""
    from companion.guidance import vector_field as vf

    rng = np.random.default_rng(5)
    n = 400
    pts = np.cumsum(rng.normal(size=(n, 2)) * rng.choice([1e-3, 2.0, 1e3], size=(n, 1)), 0)
    table = PathTable.from_points(pts, rng.normal(size=(n, 2)))
    for _ in range(5000):
        i, fk = int(rng.integers(0, n - 1)), float(rng.random())
        tan = (1.0 - fk) * table.tangents[i] + fk * table.tangents[i + 1]
        tan = tan / max(np.linalg.norm(tan), 1e-12)
        arc = table.arc_m[i] + fk * (table.arc_m[i + 1] - table.arc_m[i])
        assert table._at(i, fk, 0.0, 0.0)[4:] == (tan[0], tan[1], arc)
    x, y = rng.normal(size=(2, 20000)) * 10.0 ** rng.uniform(-8, 8, size=(2, 20000))
    for a, b in zip(x.tolist(), y.tolist(), strict=True):
        assert vf._atan(a) == float(np.arctan(a))
        assert vf._atan2(a, b) == float(np.arctan2(a, b))
