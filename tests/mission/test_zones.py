"""No-fly zone geometry: containment, signed clearance, polygon checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.path import Path

from mission.zones import (
    CircleZone,
    PolygonZone,
    ZoneSet,
    polygon_area_m2,
    polygon_clearance_m,
    polygon_is_simple,
)

SQUARE = PolygonZone(((0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)))
L_SHAPE = PolygonZone(((0, 0), (200, 0), (200, 100), (100, 100), (100, 200), (0, 200)))


def test_circle():
    c = CircleZone(10.0, -5.0, 50.0)
    pts = np.array([[10, -5], [60, -5], [10, 46], [70, -5]])
    np.testing.assert_allclose(c.clearance_m(pts), [-50, 0, 1, 10])
    assert c.contains(pts).tolist() == [True, False, False, False]
    with pytest.raises(ValueError):
        CircleZone(0, 0, 0)


def test_polygon_contains_and_clearance():
    pts = np.array([[50, 50], [50, 0], [150, 50], [0, 0], [10, 90], [-30, -40], [99, 1]])
    assert SQUARE.contains(pts).tolist() == [True, False, False, False, True, False, True]
    np.testing.assert_allclose(SQUARE.clearance_m(pts), [-50, 0, 50, 0, -10, 50, -1])
    # concave: the notch point (150, 150) is outside, 50 m from the inner edges
    assert not L_SHAPE.contains([[150, 150]])[0]
    np.testing.assert_allclose(L_SHAPE.clearance_m([[150, 150], [-30, -40]]), [50, 50])
    assert L_SHAPE.contains([[50, 150]])[0]


@settings(max_examples=50, deadline=None)
@given(st.floats(-300, 300), st.floats(-300, 300), st.floats(1, 200))
def test_regular_polygon_approaches_circle(n, e, r):
    """A 720-gon's clearance matches the circle's to the chord sagitta."""
    a = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    poly = PolygonZone(tuple(zip(r * np.cos(a), r * np.sin(a), strict=True)))
    circle = CircleZone(0.0, 0.0, r)
    sag = r * (1 - np.cos(np.pi / 720)) + 1e-9
    assert abs(poly.clearance_m([[n, e]])[0] - circle.clearance_m([[n, e]])[0]) <= sag


def test_polygon_checks():
    assert polygon_is_simple(SQUARE.vertices_ne_m)
    assert not polygon_is_simple([(0, 0), (100, 100), (100, 0), (0, 100)])
    assert polygon_area_m2(SQUARE.vertices) == pytest.approx(10000)
    with pytest.raises(ValueError):
        PolygonZone(((0, 0), (1, 1)))


# ----------------------------------------------------------------------------- against oracles

CONCAVE = np.array([[0.0, 0.0], [400.0, 0.0], [400.0, 300.0], [200.0, 100.0], [0.0, 300.0]])


def _dense_boundary(vertices, n_per_edge=2000):
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    t = np.linspace(0.0, 1.0, n_per_edge)[None, :, None]
    return (a[:, None, :] + t * (b - a)[:, None, :]).reshape(-1, 2)


@pytest.mark.parametrize("poly", [CONCAVE, CONCAVE[::-1].copy()])
def test_polygon_clearance_matches_oracle(poly):
    """Distance against a densely sampled boundary, inside against matplotlib's Path."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(-200.0, 600.0, (600, 2))
    sd = polygon_clearance_m(pts, poly)
    boundary = _dense_boundary(poly)
    dist = np.sqrt(((pts[:, None, :] - boundary[None]) ** 2).sum(-1)).min(1)
    inside = Path(poly).contains_points(pts)
    assert np.allclose(np.abs(sd), dist, atol=0.2)
    assert np.array_equal(sd < 0, inside)
    zone = PolygonZone(tuple(map(tuple, poly)))
    assert np.array_equal(zone.contains(pts), inside)
    assert np.array_equal(zone.clearance_m(pts), sd)


def test_segments_enter_against_dense_sampling():
    """A segment enters a zone iff some point along it (sampled densely) is inside."""
    rng = np.random.default_rng(5)
    a = rng.uniform(-300.0, 700.0, (400, 2))
    b = a + rng.uniform(-150.0, 150.0, (400, 2))
    s = np.linspace(0.0, 1.0, 4001)[None, :, None]
    along = a[:, None, :] + s * (b - a)[:, None, :]  # (400, 4001, 2)
    for zone in (PolygonZone(tuple(map(tuple, CONCAVE))), CircleZone(200.0, 150.0, 120.0)):
        dense = zone.contains(along).any(axis=1)
        got = zone.segments_enter(a, b)
        # dense sampling can only miss a clip of under a few centimetres
        assert np.all(got[dense])
        missed = got & ~dense
        if missed.any():
            assert np.all(zone.clearance_m(along[missed]).min(axis=1) < 0.05)
        assert dense.sum() > 10  # the test does exercise entries


def test_segment_clipping_a_corner_between_outside_samples():
    a, b = np.array([[110.0, 50.0]]), np.array([[50.0, 110.0]])  # both outside the square
    assert not SQUARE.contains(np.vstack([a, b])).any()
    assert SQUARE.segments_enter(a, b).tolist() == [True]
    # along an edge only: on the boundary, not inside
    assert SQUARE.segments_enter([[0.0, -10.0]], [[0.0, 110.0]]).tolist() == [False]
    c = CircleZone(0.0, 0.0, 10.0)
    assert c.segments_enter(
        [[-20.0, 5.0], [-20.0, 10.0]], [[20.0, 5.0], [20.0, 10.0]]
    ).tolist() == [
        True,
        False,  # tangent
    ]
    assert c.segments_enter([[3.0, 0.0]], [[3.0, 0.0]]).tolist() == [True]  # a point inside


def test_zoneset_batched_shapes_and_inflation():
    zs = ZoneSet.from_specs([("circle", 0.0, 0.0, 100.0), ("polygon", CONCAVE + [1000.0, 0.0])])
    pts = np.array([[[0.0, 0.0], [150.0, 0.0]], [[1200.0, 50.0], [5000.0, 0.0]]])  # (2, 2, 2)
    sd = zs.signed_distance(pts)
    assert sd.shape == (2, 2)
    assert np.isclose(sd[0, 0], -100.0) and np.isclose(sd[0, 1], 50.0)
    assert sd[1, 0] < 0  # inside the polygon
    assert np.isclose(sd[1, 1], 3600.0)  # nearest vertex (1400, 0)
    assert np.isclose(CircleZone(0.0, 0.0, 100.0).clearance_m(pts[0, 1]), 50.0)
    viol = zs.violation(pts, 50.0)
    assert viol[0, 0] > 0 and np.isclose(viol[0, 1], 0.0) and viol[1, 1] < 0
    assert zs.near(pts[0], 60.0)
    assert not ZoneSet.from_specs([]).near(pts, 1e6)
    assert np.all(np.isinf(ZoneSet.from_specs([]).signed_distance(pts)))
    # the set is the minimum over its zones
    flat = pts.reshape(-1, 2)
    each = np.min([z.clearance_m(flat) for z in zs.zones], axis=0)
    assert np.array_equal(zs.signed_distance(flat), each)


def test_far_zones_are_skipped_but_never_reported_closer():
    zs = ZoneSet.from_specs([("polygon", CONCAVE + [10_000.0, 0.0])])
    pts = np.zeros((3, 2))
    sd = zs.signed_distance(pts, within_m=51.0)
    assert np.all(sd >= 51.0) and np.all(sd <= zs.signed_distance(pts))
    assert np.all(zs.violation(pts, 50.0) < 0)


def test_zone_specs_of_every_kind_and_clear_errors():
    zs = ZoneSet.from_specs(
        [CircleZone(1.0, 2.0, 3.0), ("polygon", [(0, 0), (1, 0), (0, 1)]), SQUARE]
    )
    assert len(zs) == 3 and zs.circles.tolist() == [[1.0, 2.0, 3.0]] and len(zs.polygons) == 2
    with pytest.raises(ValueError, match=r"zones\[0\]"):
        ZoneSet.from_specs([("circle", 0.0, 0.0, -5.0)])
    with pytest.raises(ValueError, match=r"zones\[1\].*vertices"):
        ZoneSet.from_specs([("circle", 0.0, 0.0, 5.0), ("polygon", [(0, 0), (1, 1)])])
    with pytest.raises(ValueError, match="cannot interpret"):
        ZoneSet.from_specs(["square"])
