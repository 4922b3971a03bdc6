"""The replan's intruders: prediction to the cut time, view range, bad tracks, inside R_VO."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from companion.planning.problem import Intruders, PlanningLimits
from companion.planning.progress import CurveTable
from companion.planning.traffic import intruders_at_cut, predicted_separation, traffic_ok
from companion.state import Track

LIM = PlanningLimits()
POS = np.array([0.0, 0.0])


def test_vo_on_predicts_to_the_cut_time_vo_off_keeps_the_position_now():
    tr = [Track.level(1, 10.0, 800.0, 0.0, -25.0, 5.0)]
    flags: set[str] = set()
    intr = intruders_at_cut(tr, POS, 10.0, 10.1, LIM, flags)
    assert intr.pos_m[0] == pytest.approx([800.0 - 2.5, 0.5])
    assert intr.vel_m_s[0].tolist() == [-25.0, 5.0] and intr.radius_m[0] == LIM.vo_radius_m
    off = intruders_at_cut(tr, POS, 10.0, 10.1, replace(LIM, use_vo=False), flags)
    assert off.pos_m[0].tolist() == [800.0, 0.0] and flags == set()


def test_out_of_view_and_bad_tracks():
    flags: set[str] = set()
    far = Track.level(1, 0.0, LIM.view_range_m + 1.0, 0.0, 0.0, 0.0)
    edge = Track.level(2, 0.0, LIM.view_range_m, 0.0, 0.0, 0.0)
    bad = Track.level(3, 0.0, float("nan"), 0.0, 0.0, 0.0)
    intr = intruders_at_cut([far, edge, bad], POS, 0.0, 0.1, LIM, flags)
    assert len(intr) == 1 and intr.pos_m[0, 0] == pytest.approx(LIM.view_range_m)
    assert flags == {"bad_track"}
    assert len(intruders_at_cut([], POS, 0.0, 0.1, LIM, flags)) == 0


def test_an_intruder_inside_the_vo_radius_gets_a_smaller_radius():
    flags: set[str] = set()
    near = Track.level(1, 0.0, 30.0, 40.0, 23.0, 0.0)  # 50 m away
    intr = intruders_at_cut([near], POS, 0.0, 0.1, LIM, flags)
    assert intr.radius_m[0] == pytest.approx(45.0) and flags == {"intruder_inside_safe_radius"}


def test_traffic_ok_on_a_table():
    from companion.planning.nurbs import NurbsCurve

    n = 7
    line = NurbsCurve(np.linspace(0, 1, n)[:, None] * np.array([2000.0, 0.0]), np.ones(n), 3)
    tab = CurveTable.of_curve(line)
    assert traffic_ok(tab, Intruders.empty(), LIM) == (True, 0.0)
    head_on = Intruders(np.array([[900.0, 0.0]]), np.array([[-25.0, 0.0]]), np.array([60.0]))
    ok, viol = traffic_ok(tab, head_on, LIM)
    assert not ok and viol > 0
    aside = Intruders(np.array([[900.0, 900.0]]), np.array([[0.0, 25.0]]), np.array([60.0]))
    assert traffic_ok(tab, aside, LIM) == (True, 0.0)


def test_predicted_separation_flies_the_curve_at_airspeed_and_straight_on_past_its_end():
    from companion.planning.nurbs import NurbsCurve

    line = NurbsCurve(np.linspace([0.0, 0.0], [230.0, 0.0], 5), np.ones(5), 3)
    table = CurveTable.of_curve(line)
    # head-on along north, 30 m to the east: closest at t = 1000 / (23 + 27) = 20 s, which is
    # 460 m along, past the curve's 230 m end (straight on from there)
    intr = Intruders(np.array([[1000.0, 30.0]]), np.array([[-27.0, 0.0]]), np.array([75.0]))
    assert predicted_separation(table, intr, 23.0, 30.0) == pytest.approx(30.0, abs=1e-6)
    # a look-ahead that ends before the closest approach: the distance at its end
    assert predicted_separation(table, intr, 23.0, 10.0) == pytest.approx(
        np.hypot(1000.0 - 500.0, 30.0), abs=1e-6
    )
    assert predicted_separation(table, Intruders.empty(), 23.0, 30.0) == np.inf


def test_zones_kept_ahead_looks_at_the_curve_over_the_look_ahead_only():
    from companion.planning.nurbs import NurbsCurve
    from companion.planning.traffic import zones_kept_ahead
    from mission.zones import ZoneSet

    line = NurbsCurve(np.linspace([0.0, 0.0], [1500.0, 0.0], 7), np.ones(7), 3)
    table = CurveTable.of_curve(line)

    def kept(zones, lookahead_s=30.0):  # 30 s at 23 m/s: the first 690 m, 25 m clearance
        return zones_kept_ahead(table, ZoneSet.from_specs(zones), 25.0, 23.0, lookahead_s)

    assert kept([])
    assert kept([("circle", 900.0, 0.0, 100.0)])  # the curve enters it at 800 m: beyond
    assert kept([("circle", 820.0, 0.0, 100.0)])  # 30 m clear at 690 m
    assert not kept([("circle", 810.0, 0.0, 100.0)])  # 20 m at 690 m
    assert not kept([("circle", 500.0, 0.0, 100.0)])  # through it within the look-ahead
    assert kept([("circle", 500.0, 0.0, 100.0)], lookahead_s=10.0)  # 230 m: 170 m clear
    # a start already inside the clearance passes as long as the curve does not close in
    assert kept([("circle", -110.0, 0.0, 100.0)])
    assert not kept([("circle", 110.0, 0.0, 100.0)])
