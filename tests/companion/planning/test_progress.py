"""Mission progress and the cut point: the curve table, projection, cut, legs, waypoints."""

from __future__ import annotations

import numpy as np
import pytest

from companion.planning.initial_path import LegPlan
from companion.planning.nurbs import NurbsCurve
from companion.planning.progress import CurveTable, MissionProgress, join_index, joined
from companion.state import Waypoint


def _line(a, b, n=7) -> NurbsCurve:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return NurbsCurve(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a), np.ones(n), 3)


def _leg(a, b, yaw) -> LegPlan:
    return LegPlan(_line(a, b), True, (), {}, yaw, yaw)


WPS = [Waypoint(0, 0, 0.0), Waypoint(1000, 0, 0.0), Waypoint(1000, 800, np.pi / 2)]


def _progress(runout=None) -> MissionProgress:
    legs = [_leg((0, 0), (1000, 0), 0.0), _leg((1000, 0), (1000, 800), np.pi / 2)]
    return MissionProgress(WPS, legs, runout)


def test_table_arc_length_parameter_and_projection():
    curve = _line((0, 0), (1000, 0))
    tab = CurveTable.of_curve(curve)
    assert tab.length_m == pytest.approx(1000.0)
    s = tab.param_at(400.0)
    assert curve.evaluate(s)[0] == pytest.approx(400.0, abs=0.5)
    assert tab.project(np.array([120.0, 35.0])) == pytest.approx(120.0, abs=1e-6)
    # behind the start: negative along-track distance, not 0
    assert tab.project(np.array([-40.0, 10.0])) == pytest.approx(-40.0)
    # only the first window is searched: a point near the far end projects onto the window's end
    assert tab.project(np.array([900.0, 0.0]), window_m=250.0) < 260.0


def test_table_after_a_cut_is_the_tail_sampled():
    curve = NurbsCurve(np.array([[0, 0], [300, 50], [600, -80], [900, 40], [1200, 0.0]]),
                       np.ones(5), 3)  # fmt: skip
    tab = CurveTable.of_curve(curve)
    s_cut = tab.param_at(350.0)
    _, tail = curve.split(s_cut)
    cut = tab.after_cut(s_cut, tail)
    assert cut.s[0] == 0.0 and np.all(np.diff(cut.s) > 0) and cut.s[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(cut.points_m, tail.evaluate(cut.s), atol=1e-6)
    assert cut.length_m == pytest.approx(tab.length_m - 350.0, abs=0.5)


def test_cut_splits_ahead_of_the_aircraft_and_commits_the_piece_behind():
    p = _progress()
    flags: set[str] = set()
    p.cut(np.array([100.0, 5.0]), 2.3, flags)
    assert flags == set() and p.leg == 0
    # the table maps arc length to the parameter linearly between samples: centimetres
    assert p.tail.evaluate(0.0) == pytest.approx([102.3, 0.0], abs=0.05)
    assert len(p.head) == 1 and np.allclose(p.head[0].evaluate(1.0), p.tail.evaluate(0.0))
    assert p.table.length_m == pytest.approx(1000.0 - p.tail.evaluate(0.0)[0], abs=1e-6)
    # the aircraft behind the start: the cut stays where it is
    p = _progress()
    p.cut(np.array([-300.0, 0.0]), 2.3, flags)
    assert p.tail.evaluate(0.0) == pytest.approx([0.0, 0.0]) and p.head == ()


def test_cut_past_a_leg_end_moves_to_the_next_leg_then_to_the_final_approach():
    p = _progress()
    flags: set[str] = set()
    for north in range(0, 1000, 100):  # the projection searches near the last cut only
        p.cut(np.array([north, 0.0]), 2.3, flags)
    assert flags == set() and p.leg == 0
    p.cut(np.array([995.0, 0.0]), 10.0, flags)
    assert flags == {"leg_advanced"} and p.leg == 1
    assert p.tail.evaluate(0.0) == pytest.approx([1000.0, 5.0], abs=0.05)
    assert p.goal_pose[0].tolist() == [1000.0, 800.0] and p.goal_pose[1] == pytest.approx(np.pi / 2)
    for east in range(0, 800, 100):
        p.cut(np.array([1000.0, east]), 2.3, flags)
    assert "final_approach" not in flags
    p.cut(np.array([1000.0, 795.0]), 10.0, flags)
    assert "final_approach" in flags and p.tail is None


def test_waypoints_reached_within_the_radius_or_once_passed():
    p = _progress()
    flags: set[str] = set()
    p.update_reached(np.array([900.0, 0.0]), flags)
    assert p.next_waypoint == 1 and flags == set()
    p.update_reached(np.array([960.0, 10.0]), flags)  # within 50 m
    assert p.next_waypoint == 2 and flags == {"waypoint_reached"}
    # the last one: passed along its yaw, but only counts once the cut is on its leg
    p.update_reached(np.array([1000.0, 900.0]), flags)
    assert p.next_waypoint == 2
    p.leg = 2
    p.update_reached(np.array([1000.0, 900.0]), flags)
    assert p.mission_complete and "mission_complete" in flags


def test_path_is_head_current_next_leg_and_the_runout():
    runout = _line((1000, 800), (1000, 1100), n=4)
    p = _progress(runout)
    path = p.path()
    assert len(path) == 3 and path[1] is p.legs[1].curve and path[2] is runout
    p.cut(np.array([500.0, 0.0]), 2.3, set())
    path = p.path()
    assert len(path) == 4 and path[0] is p.head[0] and path[1] is p.tail
    ends = [(c.evaluate(1.0), d.evaluate(0.0)) for c, d in zip(path, path[1:], strict=False)]
    assert all(np.allclose(e, s, atol=1e-6) for e, s in ends)  # end to end
    assert len(_progress(None).path()) == 2  # no run-out configured


def test_the_leg_catches_up_when_the_aircraft_reached_the_next_legs_end():
    """The cut held on leg 0 (e.g. a projection caught in a loop the aircraft has left) while
    guidance flew leg 1's piece to its end: the planner continues from there, not from leg 0."""
    wps = [*WPS, Waypoint(0, 800, np.pi)]
    legs = [
        _leg((0, 0), (1000, 0), 0.0),
        _leg((1000, 0), (1000, 800), np.pi / 2),
        _leg((1000, 800), (0, 800), np.pi),
    ]
    p = MissionProgress(wps, legs, None)
    flags: set[str] = set()
    p.update_reached(np.array([990.0, 0.0]), flags)  # leg 0's goal: the cut may lag, that is all
    assert p.leg == 0 and p.next_waypoint == 2 and "leg_resync" not in flags
    p.update_reached(np.array([1000.0, 790.0]), flags)  # leg 1's goal, still on leg 0
    assert p.leg == 2 and p.next_waypoint == 3 and {"leg_resync", "leg_advanced"} <= flags
    assert p.tail is legs[2].curve and p.head == () and p.path() == (legs[2].curve,)


def test_off_path_is_the_distance_to_the_projection_and_behind_the_start_to_its_line():
    p = _progress()
    assert p.off_path_m(np.array([200.0, 30.0])) == pytest.approx(30.0)
    # late on the line the curve starts along: where the curve expects it (the cut waits)
    assert p.off_path_m(np.array([-300.0, 0.0])) == pytest.approx(0.0, abs=1e-9)
    assert p.off_path_m(np.array([-300.0, 120.0])) == pytest.approx(120.0)
    # beyond the projection window (250 m) it is far from the point it projects onto
    assert p.off_path_m(np.array([900.0, 0.0])) == pytest.approx(650.0, abs=5.0)


def test_rejoin_flies_from_the_aircraft_to_the_next_waypoint_not_reached_and_ends_there():
    """The aircraft is on leg 1's line 300 m past waypoint 1 it never reached (guidance took
    it there): the current curve becomes a fresh one from it, on its course, to waypoint 1,
    and guidance's path ends at waypoint 1 until the cut gets there."""
    p = _progress(_line((1000, 800), (1000, 1100), n=4))
    flags: set[str] = set()
    pos = np.array([1000.0, 300.0])
    p.rejoin(pos, np.pi / 2, 100.0, flags)
    assert flags == {"rejoined"} and p.leg == 0 and p.next_waypoint == 1 and p.head == ()
    assert np.allclose(p.tail.evaluate(0.0)[:2], pos) and np.allclose(
        p.tail.evaluate(1.0)[:2], [1000, 0]
    )
    d0 = p.tail.derivative(0.0)[:2]
    assert np.arctan2(d0[1], d0[0]) == pytest.approx(np.pi / 2)  # on the aircraft's course
    assert not p.static_ok  # the searches shape it next
    path = p.path()  # not the next leg (the aircraft is on it): straight on past waypoint 1
    assert len(path) == 2 and path[0] is p.tail and path[1] is not p.legs[1].curve
    assert np.allclose(path[1].evaluate(0.0)[:2], [1000, 0])
    assert np.allclose(path[1].evaluate(1.0)[:2], [1200, 0])  # on its yaw, two turn radii
    assert p.off_path_m(pos) == pytest.approx(0.0, abs=1e-6)
    # flown to waypoint 1, the cut moves on to leg 1 and the path has the next leg again
    along = CurveTable.of_curve(p.tail)
    for arc in np.arange(0.0, along.length_m + 10.0, 10.0):
        at = np.array([np.interp(arc, along.arc_m, along.points_m[:, i]) for i in range(2)])
        p.update_reached(at, flags)
        p.cut(at, 2.3, flags)
        assert p.off_path_m(at) < 1.0 or p.leg == 1
    assert p.leg == 1 and p.next_waypoint == 2 and not p.rejoining
    assert p.path()[-1] is p.runout and "leg_advanced" in flags
    # a rejoin after a waypoint reached behind the cut aims at the one after it
    q = _progress()
    q.update_reached(np.array([1000.0, 0.0]), set())
    assert q.leg == 0 and q.next_waypoint == 2
    q.rejoin(np.array([1200.0, 400.0]), np.pi, 100.0, set())
    assert q.leg == 1 and np.allclose(q.tail.evaluate(1.0)[:2], [1000, 800])


def test_joined_is_both_curves_end_to_end_through_the_join_point():
    a = NurbsCurve(np.array([[0, 0], [100, 10], [300, -20], [500, 0], [700, 0]], float),
                   np.array([1.0, 2.0, 0.5, 1.0, 3.0]), 3)  # fmt: skip
    b = _line((700, 0), (700, 900), n=6)
    c = joined(a, b)
    j = join_index(c)
    assert j == a.n_ctrl - 1 and join_index(a) is None and join_index(b) is None
    assert np.allclose(c.control_points[j], [700, 0])
    s = np.linspace(0.0, 1.0, 201)
    t = float(c.knots[j + 1])  # the join's parameter
    pa = a.evaluate(s)[:, :2]
    pb = b.evaluate(s)[:, :2]
    assert np.allclose(c.evaluate(s * t)[:, :2], pa, atol=1e-8)  # each piece keeps its shape
    assert np.allclose(c.evaluate(t + s * (1 - t))[:, :2], pb, atol=1e-8)
    head, tail = c.split(0.5 * t)  # a cut before the join keeps it; one past it does not
    assert join_index(tail) is not None and join_index(c.split(t + 0.1 * (1 - t))[1]) is None


def test_span_plans_through_the_next_waypoint_and_the_cut_past_it_goes_on():
    """Near waypoint 1 the current curve and leg 1's become one curve to waypoint 2, through
    waypoint 1 on its yaw; it counts only when reached, and once the cut is past it the
    progress is on leg 1 as if it had got there by the leg's end."""
    p = _progress()
    flags: set[str] = set()
    for north in range(0, 701, 100):
        p.cut(np.array([float(north), 0.0]), 2.3, flags)
    assert p.can_span(460.0) and not p.can_span(200.0)
    curve, table = p.spanned()
    p.span(curve, table, flags)
    assert "spanned" in flags and p.via == 1 and p.leg == 1 and p.next_waypoint == 1
    assert not p.can_span(460.0)
    assert np.allclose(p.tail.evaluate(1.0)[:2], [1000, 800])
    pos, yaw = p.via_pose
    assert np.allclose(pos, [1000, 0]) and yaw == 0.0
    assert np.allclose(p.tail.control_points[join_index(p.tail)][:2], [1000, 0])
    assert p.goal_pose[1] == np.pi / 2
    # abeam of waypoint 1 but 80 m wide (radius 50): not reached while the cut is before it
    p.update_reached(np.array([1010.0, -80.0]), flags)
    assert p.next_waypoint == 1
    along = p.table
    for arc in np.arange(0.0, 400.0, 10.0):
        at = np.array([np.interp(arc, along.arc_m, along.points_m[:, i]) for i in range(2)])
        p.update_reached(at, flags)
        p.cut(at, 2.3, flags)
    assert p.next_waypoint == 2 and p.via is None and p.leg == 1
    assert join_index(p.tail) is None and "leg_advanced" not in flags


def test_a_rejoin_while_spanned_aims_at_the_waypoint_passed_through():
    p = _progress()
    for north in range(0, 701, 100):
        p.cut(np.array([float(north), 0.0]), 2.3, set())
    p.span(*p.spanned(), set())
    p.rejoin(np.array([800.0, 300.0]), 0.0, 100.0, set())
    assert p.via is None and p.leg == 0 and np.allclose(p.tail.evaluate(1.0)[:2], [1000, 0])


def test_through_reached_once_the_waypoint_the_curve_flies_through_counts():
    p = _progress()
    flags: set[str] = set()
    p.cut(np.array([900.0, 0.0]), 2.3, flags)
    p.update_reached(np.array([900.0, 0.0]), flags)
    assert not p.through_reached()  # 100 m short of waypoint 1
    p.cut(np.array([960.0, 0.0]), 2.3, flags)
    p.update_reached(np.array([960.0, 0.0]), flags)  # within its 50 m
    assert p.leg == 0 and p.next_waypoint == 2 and p.through_reached()
    p.rejoin(np.array([960.0, 0.0]), 0.0, 100.0, flags)  # what the planner then does
    assert p.leg == 1 and not p.through_reached()
    assert np.allclose(p.tail.evaluate(1.0)[:2], [1000, 800])
    # spanned: the via waypoint is the one flown through
    q = _progress()
    for north in range(0, 701, 100):
        q.cut(np.array([float(north), 0.0]), 2.3, set())
    q.span(*q.spanned(), set())
    assert not q.through_reached()
    q.update_reached(np.array([970.0, 20.0]), set())
    assert q.next_waypoint == 2 and q.through_reached()
    # the last waypoint reached is the mission's end, not a waypoint to fly on from
    last = _progress()
    last.leg, last.next_waypoint = 1, 2
    last.update_reached(np.array([1000.0, 790.0]), set())
    assert last.mission_complete and not last.through_reached()
