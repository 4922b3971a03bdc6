"""The compiled zone violation against mission.zones' numpy ZoneSet.violation, bit for bit."""

from __future__ import annotations

import numpy as np

from companion.planning.zone_kernel import zone_arrays, zone_violation
from mission.zones import CircleZone, PolygonZone, ZoneSet


def _zones(rng) -> ZoneSet:
    zones = []
    for _ in range(int(rng.integers(0, 6))):
        c = rng.normal(size=2) * 500.0
        if rng.random() < 0.5:
            zones.append(CircleZone(float(c[0]), float(c[1]), float(rng.uniform(10.0, 300.0))))
        else:
            n = int(rng.integers(3, 9))
            ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
            r = rng.uniform(20.0, 300.0, n)
            verts = np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)])
            zones.append(PolygonZone(tuple(map(tuple, verts.tolist()))))
    return ZoneSet(tuple(zones))


def test_compiled_zone_violation_is_the_numpy_one_bit_for_bit():
    rng = np.random.default_rng(21)
    checked = 0
    for case in range(600):
        try:
            zs = _zones(rng)
        except ValueError:  # a self-intersecting polygon drawn: not a zone
            continue
        pts = rng.normal(size=(int(rng.integers(1, 200)), 2)) * 600.0
        for v in zs.polygons:  # on vertices and on edges: the boundary cases
            pts = np.vstack([v, 0.5 * (v + np.roll(v, -1, axis=0)), pts])
        if case % 9 == 0:
            pts[0] = np.nan
        inflate = float(rng.choice([0.0, 60.0, 65.0]))
        want = zs.violation(pts, inflate)
        got = zone_violation(np.ascontiguousarray(pts), inflate, *zone_arrays(zs))
        np.testing.assert_array_equal(got, want)
        checked += 1
    assert checked > 300
