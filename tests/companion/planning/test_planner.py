"""Planner.step: fast path, replanning, fallback, leg advance, determinism, bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from companion.planning.initial_path import Waypoint
from companion.planning.planner import Planner, PlannerConfig
from companion.planning.problem import PlanningLimits
from companion.state import Track, VehicleState

V = 23.0


def _frozen():
    return 0.0


WPS = [Waypoint(0, 0, 0.0), Waypoint(2000, 0, 0.0), Waypoint(2000, 1500, None)]
_LEGS = []


def _planner(seed=0, **cfg):
    if not _LEGS:  # the offline initial path is planned once for the module
        _LEGS.extend(Planner(WPS, (), PlannerConfig(offline_evals=6000), seed=1).legs)
    return Planner(WPS, (), PlannerConfig(**cfg), seed=seed, clock=_frozen, legs=_LEGS)


def _state(t, north, east=0.0, course=0.0):
    return VehicleState(t, north, east, -120.0, V * np.cos(course), V * np.sin(course))


def _head_on(t, start=1400.0):
    return [Track.level(7, t, start - 25.0 * t, 0.0, -25.0, 0.0)]


def test_fast_path_without_traffic_or_zones():
    p = _planner()
    r = p.step(_state(0.0, 0.0), [], 0.0)
    assert "fast_path" in r.flags and not r.optimised and r.feasible
    # the path starts at the aircraft and reaches the first waypoint
    assert np.allclose(r.path[0].evaluate(0.0), [0, 0])
    assert r.leg_index == 0 and r.next_waypoint == 1


def test_replans_around_a_head_on_intruder_keeping_continuity():
    p = _planner()
    prev = None
    changed = 0
    for k in range(80):
        t = 0.1 * k
        r = p.step(_state(t, V * t), _head_on(t, start=1300.0), t)  # meets us at ~27 s
        assert r.intruders_in_view == 1
        tail = r.current
        if prev is not None:
            # the new curve starts exactly where the previous one was cut, same tangent
            s_cut = prev.closest_parameter(tail.evaluate(0.0))
            assert np.allclose(prev.evaluate(s_cut), tail.evaluate(0.0), atol=1e-6)
            d0, d1 = prev.derivative(s_cut), tail.derivative(0.0)
            assert np.allclose(d0 / np.linalg.norm(d0), d1 / np.linalg.norm(d1), atol=1e-6)
        prev = tail
        changed += r.accepted
    assert changed >= 1
    # the accepted path clears the intruder's predicted track
    assert r.feasible
    pts = prev.evaluate(np.linspace(0, 1, 400))
    assert np.abs(pts[:, 1]).max() > 50.0  # it swerved


def _crossing(t):
    return [Track.level(8, t, 700.0, -600.0 + 25.0 * t, 0.0, 25.0)]


def _no_traffic(t):
    return []


KNOWN_FLAGS = {
    "fast_path", "validated", "rebased", "fresh_base", "no_freedom", "infeasible_kept_previous",
    "infeasible_best_effort", "intruder_inside_safe_radius", "bad_track", "bad_state",
    "waypoint_reached", "mission_complete", "leg_advanced", "final_approach", "leg_resync",
    "leg_infeasible", "nothing_to_improve", "band_base", "band_resolution",
}  # fmt: skip


def _fly(seed, traffic, steps=25, **cfg):
    """Control points of every step's path, and the results, flying straight ahead."""
    p = _planner(seed, **cfg)
    paths, results = [], []
    for k in range(steps):
        t = 0.1 * k
        r = p.step(_state(t, V * t), traffic(t), t)
        paths.append(np.concatenate([c.control_points.ravel() for c in r.path]))
        results.append(r)
    return paths, results


def _same(a, b):
    return len(a) == len(b) and all(
        x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b, strict=True)
    )


def test_same_seed_and_inputs_give_the_same_paths():
    a, _ = _fly(5, _head_on)
    b, _ = _fly(5, _head_on)
    assert _same(a, b)


def test_different_inputs_give_defined_and_different_results():
    # 6 s: long enough for the optimiser's answers (seeded) to be taken
    base, _ = _fly(5, _head_on, steps=60)
    for seed, traffic in ((6, _head_on), (5, _crossing), (5, _no_traffic)):
        paths, results = _fly(seed, traffic, steps=60)
        assert not _same(paths, base), (seed, traffic.__name__)
        for r in results:  # defined: a continuous, finite path and known flags
            assert r.flags <= KNOWN_FLAGS and np.isfinite(r.violation)
            assert all(np.all(np.isfinite(c.control_points)) for c in r.path)
            ends = zip(r.path, r.path[1:], strict=False)
            assert all(np.allclose(c.evaluate(1.0), d.evaluate(0.0), atol=1e-6) for c, d in ends)
        if traffic is _no_traffic:
            assert all(r.flags == {"fast_path"} and not r.optimised for r in results)
        else:
            assert any(r.optimised for r in results) and results[-1].intruders_in_view == 1


def test_direction_bands_never_change_a_step_the_search_solves():
    # the head-on is solved by the search around the previous curve at every step: with the
    # bands' rescue on (the default) or off, the same paths (the rescue once replaced such a
    # search by one around the bands' curve, and the step ended infeasible)
    assert PlannerConfig().bands
    on, r_on = _fly(5, _head_on, steps=60)
    off, r_off = _fly(5, _head_on, steps=60, bands=False)
    assert any(r.optimised and r.accepted for r in r_on)
    assert _same(on, off)
    assert [r.flags for r in r_on] == [r.flags for r in r_off]
    assert all(r.feasible for r in r_on[-10:])


def test_direction_bands_rescue_a_search_with_no_way_out():
    # one free control point cannot turn the path off a head-on 1000 m ahead: the search
    # alone stays infeasible; the bands' curve (turn right onto a clear track, hold, back to
    # the goal) is the way out, searched around and flown
    def fly(bands):
        p = _planner(bands=bands, max_free=1)
        return [p.step(_state(0.1 * k, V * 0.1 * k), _head_on(0.1 * k, 1000.0), 0.1 * k)
                for k in range(20)]  # fmt: skip

    alone, rescued = fly(False), fly(True)
    assert not any(r.feasible for r in alone[:5])
    assert not {"band_base", "band_resolution"} & set().union(*(r.flags for r in alone))
    first = rescued[0]
    assert first.flags & {"band_base", "band_resolution"} and first.accepted and first.feasible
    assert all(r.feasible for r in rescued)
    pts = first.current.evaluate(np.linspace(0, 1, 400))
    assert pts[:, 1].max() > 50.0  # to the right (east of a northbound course)
    # VO off (the plain replanner) has no rescue: the bands predict the intruders' motion
    # (a parked intruder 600 m ahead: the first step stays infeasible, the bands would take it)
    p = _planner(max_free=1, limits=PlanningLimits(use_vo=False))
    parked = [Track.level(7, 0.0, 600.0, 0.0, 0.0, 0.0)]
    results = [p.step(_state(0.1 * k, V * 0.1 * k), parked, 0.1 * k) for k in range(10)]
    assert not results[0].feasible
    assert not {"band_base", "band_resolution"} & set().union(*(r.flags for r in results))


def test_infeasible_keeps_previous_curve_and_flags_it():
    # an intruder 130 m ahead closing at 48 m/s: nothing within the turn radius escapes VO^tau
    # (the paper's rule: no best effort, and no separation-first choice of another curve)
    cfg = dict(best_effort=False, separation_first=False)
    p = _planner(**cfg)
    r0 = p.step(_state(0.0, 0.0), [], 0.0)
    before = r0.current
    tracks = [Track.level(9, 0.1, 2.3 + 130.0, 0.0, -25.0, 0.0)]
    r = p.step(_state(0.1, 2.3), tracks, 0.1)
    assert "infeasible_kept_previous" in r.flags and not r.accepted and not r.feasible
    tail = r.current
    s = np.linspace(0, 1, 50)
    # same geometry as before: the tail is just the old curve from the cut on
    u = before.closest_parameter(tail.evaluate(0.0))
    assert np.allclose(tail.evaluate(s), before.evaluate(u + (1 - u) * s), atol=1e-6)


def test_bad_input_gives_flags_not_exceptions():
    p = _planner()
    r = p.step(_state(0.0, float("nan")), [], 0.0)
    assert "bad_state" in r.flags and r.path
    r = p.step(_state(0.1, 2.3), [Track.level(1, 0.1, float("nan"), 0, 0, 0)], 0.1)
    assert "bad_track" in r.flags and r.intruders_in_view == 0
    # an intruder already inside R_safe, flying alongside
    r = p.step(_state(0.2, 4.6), [Track.level(2, 0.2, 30.0, 20.0, V, 0.0)], 0.2)
    assert "intruder_inside_safe_radius" in r.flags
    assert np.isfinite(r.violation)


def test_legs_advance_as_waypoints_are_passed():
    p = _planner()
    t, north = 0.0, 0.0
    seen = set()
    # fly the first leg exactly along the (straight) path
    while north < 2000.0 + 60.0:
        r = p.step(_state(t, north), [], t)
        seen |= r.flags
        t += 0.1
        north += V * 0.1
    assert "waypoint_reached" in seen and "leg_advanced" in seen
    assert r.leg_index == 1 and r.next_waypoint == 2
    # the path now runs from the first leg's end into the second leg
    assert any(np.allclose(c.evaluate(1.0), [2000, 1500], atol=1e-6) for c in r.path)


def test_vo_off_uses_current_positions():
    lim = replace(PlanningLimits(), use_vo=False)
    p = _planner(limits=lim)
    r = p.step(_state(0.0, 0.0), _head_on(0.0, start=1000.0), 0.0)
    assert r.intruders_in_view == 1 and r.optimised


def test_refine_keeps_the_curve_and_adds_control_points():
    from companion.planning.initial_path import refine

    tail = _LEGS[0].curve.split(0.9)[1] if _LEGS else None
    if tail is None:
        _planner()
        tail = _LEGS[1].curve.split(0.85)[1]
    r = refine(tail, 10)
    assert r.n_ctrl == 10 and tail.n_ctrl < 10
    s = np.linspace(0, 1, 501)
    for p in tail.evaluate(s):
        assert np.min(np.linalg.norm(r.evaluate(s) - p, axis=1)) < 1.0  # same geometry
    assert np.allclose(r.evaluate(0.0), tail.evaluate(0.0))
    assert np.isclose(r.curvature(0.0), tail.curvature(0.0), atol=1e-12)
    assert np.isclose(r.length(), tail.length(), rtol=1e-9)


def test_cut_waits_for_an_aircraft_behind_the_path_start():
    # the aircraft is 300 m behind the start (e.g. the first replan came back late): the cut
    # must not run ahead along the path at airspeed while it catches up
    p = _planner()
    for k in range(50):
        r = p.step(_state(0.1 * k, -300.0 + V * 0.1 * k), [], 0.1 * k)
        assert np.allclose(r.current.evaluate(0.0), [0.0, 0.0], atol=1e-6), k
    # at the start the cut moves on again, airspeed * t_s ahead of the aircraft
    r = p.step(_state(5.0, 0.0), [], 5.0)
    start = r.current.evaluate(0.0)
    assert 2.0 < start[0] < 2.6 and abs(start[1]) < 0.1
