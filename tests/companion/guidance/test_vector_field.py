"""Vector-field guidance: field properties and convergence with a Dubins aircraft."""

from __future__ import annotations

import numpy as np

from companion.guidance.vector_field import (
    NEW_PATH_HINT,
    GuidanceParams,
    PathTable,
    guidance_command,
    vector_field,
)
from companion.sim.dubins import DubinsParams, DubinsState, dubins_step
from tests.companion.guidance.paths import hairpin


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


def _northmost(table, state, params, hint, seconds=40.0, dt=0.02):
    dp, north = DubinsParams(params.airspeed_m_s, params.kappa_max_per_m), state.north_m
    for _ in range(int(seconds / dt)):
        cmd = guidance_command(table, state.position_m, state.course_rad, params, hint)
        hint, state = cmd.index, dubins_step(state, cmd.turn_rate_rad_s, dt, dp)
        north = max(north, state.north_m)
    return north


def test_a_new_path_is_followed_from_its_start_not_from_its_globally_closest_point():
    table, params = hairpin(), GuidanceParams(airspeed_m_s=23.0)
    aircraft = np.array([2.0, 130.0])  # 130 m east of the start, 110 m from the way back
    _, dist, arc, _ = vector_field(table, aircraft, params)  # no hint: the global closest
    assert abs(dist - 110.0) < 0.5 and arc > 900.0  # on the way back: the loop would be cut
    phi, dist, arc, _ = vector_field(table, aircraft, params, NEW_PATH_HINT)
    assert arc < 5.0 and abs(dist - 130.0) < 0.5  # the start of the path
    assert phi[1] < 0.0  # converging west onto it
    assert guidance_command(table, aircraft, 0.0, params, NEW_PATH_HINT).arc_m < 5.0
    # flown from there: the loop from its start, against straight onto the way back south
    start = DubinsState(2.0, 130.0, 0.0)
    assert _northmost(table, start, params, NEW_PATH_HINT) > 380.0
    assert _northmost(table, start, params, None) < 150.0


def test_a_new_path_search_widens_when_the_aircraft_is_further_along_it():
    table, params = hairpin(), GuidanceParams(airspeed_m_s=23.0)
    _, dist, arc, _ = vector_field(table, np.array([300.0, -5.0]), params, NEW_PATH_HINT)
    assert abs(arc - 300.0) < 1.0 and abs(dist - 5.0) < 1e-6  # beyond the window: found


# The reference the compiled guidance is held to: the same formulas on numpy arrays and Python
# floats (numpy's hypot is the C library's, as numba's; atan and atan2 from math, which are
# the C library's, whereas numpy's may be SIMD code with other last bits).


def _ref_closest(table, q, hint, window=30, near=6):
    pts, tan, arc = table.points_m, table.tangents, table.arc_m
    ab = pts[1:] - pts[:-1]
    ab2 = np.maximum((ab * ab).sum(1), 1e-12)
    n_seg = len(pts) - 1

    def argmin(lo, hi):
        f = np.clip(((q - pts[lo:hi]) * ab[lo:hi]).sum(1) / ab2[lo:hi], 0.0, 1.0)
        c = pts[lo:hi] + f[:, None] * ab[lo:hi]
        d = c - q
        k = int(np.argmin((d * d).sum(1)))
        return lo + k, float(f[k]), c[k]

    k = None
    if hint is not None:
        lo, hi = max(0, hint - near), min(n_seg, hint + near)
        k, f, c = argmin(lo, hi)
        if k == lo and lo > 0 or k == hi - 1 and hi < n_seg:
            lo, hi = max(0, hint - window), min(n_seg, hint + window)
            k, f, c = argmin(lo, hi)
            if k == lo and lo > 0 or k == hi - 1 and hi < n_seg:
                k = None
    if k is None:
        k, f, c = argmin(0, n_seg)
    u = (1.0 - f) * tan[k] + f * tan[k + 1]
    u = u / max(float(np.sqrt(u @ u)), 1e-12)
    return k, c, u, float(arc[k] + f * (arc[k + 1] - arc[k]))


def _ref_field(table, q, gp, hint):
    import math

    k, c, u, s = _ref_closest(table, q, hint)
    d = c - q
    dist = float(np.hypot(d[0], d[1]))
    nrm = d / dist if dist > 1e-9 else np.zeros(2)
    g = (2.0 / math.pi) * math.atan(gp.k_f_per_m * dist)
    h = math.sqrt(max(1.0 - g * g, 0.0))
    alpha = 1.0
    if gp.open_end and gp.fade_m > 0:
        alpha = min(max((table.length_m - s) / gp.fade_m, 0.0), 1.0)
    phi = g * nrm + (alpha * h) * u
    norm = float(np.hypot(phi[0], phi[1]))
    return (u if norm < 1e-9 else phi / norm), dist, s, k


def _ref_command(table, q, course, gp, hint):
    import math

    def wrap(a):
        return (a + math.pi) % (2.0 * math.pi) - math.pi

    v = gp.airspeed_m_s
    f, dist, s, k = _ref_field(table, q, gp, hint)
    psi_r = math.atan2(v * f[1], v * f[0])
    lead = v * gp.dt_ff_s
    ahead = np.array([q[0] + lead * math.cos(course), q[1] + lead * math.sin(course)])
    g, _, _, _ = _ref_field(table, ahead, gp, k)
    omega = wrap(math.atan2(v * g[1], v * g[0]) - psi_r) / gp.dt_ff_s
    omega += gp.k_psi_per_s * wrap(psi_r - course)
    limit = v * gp.kappa_max_per_m
    return (v * f[0], v * f[1], psi_r, min(max(omega, -limit), limit), dist, s, k)


def _random_table(rng, m):
    s = np.linspace(0.0, rng.uniform(0.2, 4.0) * np.pi, m)
    r = rng.uniform(50.0, 2000.0)
    pts = np.column_stack([r * np.cos(s) + rng.uniform(0.0, 200.0) * s, r * np.sin(s)])
    if rng.random() < 0.3:
        pts = np.cumsum(rng.normal(size=(m, 2)) * rng.choice([1e-3, 3.0, 1e3], size=(m, 1)), 0)
    tan = None if rng.random() < 0.5 else rng.normal(size=(m, 2))
    return PathTable.from_points(pts, tan)


def test_compiled_guidance_gives_the_reference_formulas_bits():
    rng = np.random.default_rng(3)
    for case in range(40):
        m = int(rng.integers(2, 600))
        table = _random_table(rng, m)
        gp = GuidanceParams(
            airspeed_m_s=float(rng.uniform(15.0, 45.0)),
            kappa_max_per_m=1.0 / float(rng.uniform(50.0, 300.0)),
            fade_m=float(rng.choice([0.0, 100.0])),
            open_end=bool(case % 3),
        )
        for k in range(150):
            q = table.points_m[int(rng.integers(0, m))] + rng.normal(size=2) * rng.choice(
                [0.01, 3.0, 50.0, 500.0]
            )
            course = float(rng.uniform(-np.pi, np.pi))
            hint = None if k % 5 == 0 else int(rng.integers(0, m - 1))
            cmd = guidance_command(table, q, course, gp, hint)
            got = (*cmd.field_ne_m_s, cmd.course_rad, cmd.turn_rate_rad_s, cmd.distance_m)
            assert got + (cmd.arc_m, cmd.index) == _ref_command(table, q, course, gp, hint)


def test_compiled_stretch_of_steps_is_the_stepwise_loop_bit_for_bit():
    from companion.guidance.kernels import fly
    from companion.guidance.vector_field import fly_params

    rng = np.random.default_rng(4)
    for _ in range(20):
        table = _random_table(rng, int(rng.integers(50, 600)))
        gp = GuidanceParams(airspeed_m_s=float(rng.uniform(15.0, 45.0)))
        dp = DubinsParams(gp.airspeed_m_s, gp.kappa_max_per_m)
        p0 = table.points_m[0] + rng.normal(size=2) * 30.0
        state = DubinsState(float(p0[0]), float(p0[1]), float(rng.uniform(-np.pi, np.pi)))
        n = 300
        rows, courses = np.zeros((n, 2)), np.zeros(n)
        rows[0] = state.north_m, state.east_m
        courses[0] = state.course_rad
        out = fly(*table.arrays(), state.north_m, state.east_m, state.course_rad, -1, 0, n,
                  0.02, *fly_params(gp), dp.airspeed_m_s, dp.max_turn_rate_rad_s, rows,
                  courses)  # fmt: skip
        hint, far = None, 0.0
        for k in range(n):
            assert (rows[k, 0], rows[k, 1], courses[k]) == (
                state.north_m,
                state.east_m,
                state.course_rad,
            )
            cmd = guidance_command(table, state.position_m, state.course_rad, gp, hint)
            hint, far = cmd.index, max(far, cmd.distance_m)
            state = dubins_step(state, cmd.turn_rate_rad_s, 0.02, dp)
        assert out == (state.north_m, state.east_m, state.course_rad, hint, far)


def test_table_arrays_are_the_numpy_forms():
    rng = np.random.default_rng(6)
    for case in range(300):
        m = int(rng.integers(2, 200))
        p = np.cumsum(rng.normal(size=(m, 2)) * rng.choice([1e-8, 2.0, 1e3], size=(m, 1)), 0)
        p[rng.integers(0, m, 2)] = p[0]  # repeated points: zero-length segments
        t = rng.normal(size=(m, 2)) * rng.choice([1e-14, 1.0, 1e6], size=(m, 1))
        t[rng.integers(0, m)] = [np.inf, 1.0] if case % 2 else [np.nan, 1.0]
        table = PathTable.from_points(p, t)
        with np.errstate(invalid="ignore"):
            norm = np.linalg.norm(t, axis=1, keepdims=True)
            unit = np.where(norm > 1e-12, t / np.maximum(norm, 1e-12), np.nan)
        seg = np.diff(p, axis=0)
        seg_t = seg / np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-12)
        unit = np.where(np.isnan(unit), np.vstack([seg_t, seg_t[-1:]]), unit)
        np.testing.assert_array_equal(table.tangents, unit)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(seg, axis=1))])
        np.testing.assert_array_equal(table.arc_m, arc)
        ab, ab2 = table._segments()
        np.testing.assert_array_equal(ab, seg)
        np.testing.assert_array_equal(ab2, np.maximum((seg * seg).sum(1), 1e-12))
