"""No-fly zones in the local horizontal frame: circles and simple polygons, and their geometry.

The one implementation of zone geometry, used by scoring and by the planner's hot path.
Inputs are (north_m, east_m) about the scenario origin; zones are stateless frozen dataclasses
with vectorised geometry: ``contains(points (..., 2)) -> (...,) bool``,
``clearance_m(points (..., 2)) -> (...,)`` — the signed horizontal distance to the zone
boundary, positive outside, negative inside, 0 on the boundary (a point on the boundary is not
inside) — and ``segments_enter(a (N, 2), b (N, 2)) -> (N,) bool`` (does the straight segment
pass inside; exact, for samples that straddle a corner). :class:`ZoneSet` holds all zones of a
mission: the signed distance to the nearest one and the violation of zones inflated by a
margin (``inflate_m - signed_distance``, > 0 inside), for N points against M zones in numpy.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "BOUNDARY_TOL_M",
    "CircleZone",
    "PolygonZone",
    "Zone",
    "ZoneSet",
    "circle_clearance_m",
    "polygon_clearance_m",
    "polygon_is_simple",
    "polygon_area_m2",
]


BOUNDARY_TOL_M = 1e-9
"""A polygon point closer than this to the boundary counts as on it (not inside)."""


def _points(points) -> np.ndarray:
    """Points as a float array (..., 2); a single (2,) point becomes (1, 2)."""
    p = np.asarray(points, dtype=float)
    if p.ndim == 1:
        p = p.reshape(1, 2)
    if p.ndim < 2 or p.shape[-1] != 2:
        raise ValueError(f"points must have shape (..., 2), got {p.shape}")
    return p


def circle_clearance_m(points: np.ndarray, north_m: float, east_m: float, radius_m: float):
    """Signed distance (N,) from points (N, 2) to a circle's boundary; negative inside."""
    return np.sqrt((points[:, 0] - north_m) ** 2 + (points[:, 1] - east_m) ** 2) - radius_m


def polygon_clearance_m(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Signed distance (N,) from points (N, 2) to a simple polygon (V, 2); negative inside.

    The distance is to the nearest edge; the sign comes from the even-odd rule (a ray from
    each point towards +east, counting the edges it crosses).
    """
    q = points[:, None, :]
    a = vertices[None, :, :]
    b = np.roll(vertices, -1, axis=0)[None, :, :]
    ab = b - a
    aq = q - a
    ab2 = np.maximum((ab * ab).sum(-1), 1e-12)
    t = np.clip((aq * ab).sum(-1) / ab2, 0.0, 1.0)
    dx = aq[..., 0] - t * ab[..., 0]
    dy = aq[..., 1] - t * ab[..., 1]
    dist = np.sqrt((dx * dx + dy * dy).min(axis=1))
    an, ae = a[..., 0], a[..., 1]
    bn, be = b[..., 0], b[..., 1]
    qn, qe = q[..., 0], q[..., 1]
    straddle = (an > qn) != (bn > qn)
    with np.errstate(divide="ignore", invalid="ignore"):
        e_cross = ae + (qn - an) * (be - ae) / np.where(bn != an, bn - an, 1.0)
    inside = (straddle & (qe < e_cross)).sum(axis=1) % 2 == 1
    return np.where(inside, -dist, dist)


@dataclass(frozen=True)
class CircleZone:
    """A circular no-fly zone: centre (north_m, east_m), radius_m > 0."""

    north_m: float
    east_m: float
    radius_m: float

    def __post_init__(self) -> None:
        for name in ("north_m", "east_m", "radius_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"CircleZone.{name} must be finite")
        if self.radius_m <= 0:
            raise ValueError(f"CircleZone.radius_m must be > 0, got {self.radius_m}")

    @property
    def bounding_disc(self) -> tuple[float, float, float]:
        """(north_m, east_m, radius_m) of a disc holding the zone: the circle itself."""
        return (self.north_m, self.east_m, self.radius_m)

    @property
    def bbox(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): the zone's (north, east) bounding box."""
        lo = np.array([self.north_m, self.east_m]) - self.radius_m
        return lo, lo + 2 * self.radius_m

    def clearance_m(self, points) -> np.ndarray:
        """Signed distance (...,) from the boundary, negative inside."""
        p = _points(points)
        flat = p.reshape(-1, 2)
        return circle_clearance_m(flat, self.north_m, self.east_m, self.radius_m).reshape(
            p.shape[:-1]
        )

    def contains(self, points) -> np.ndarray:
        """(...,) bool: strictly inside."""
        return self.clearance_m(points) < 0.0

    def segments_enter(self, a, b) -> np.ndarray:
        """(N,) bool: does segment a[i]-b[i] ((N, 2) each) pass strictly inside the circle?"""
        a, b = _points(a), _points(b)
        c = np.array([self.north_m, self.east_m])
        ab = b - a
        den = np.sum(ab * ab, axis=1)
        num = np.sum((c - a) * ab, axis=1)
        s = np.clip(np.divide(num, den, out=np.zeros_like(num), where=den != 0), 0.0, 1.0)
        closest = a + s[:, None] * ab - c
        return np.hypot(closest[:, 0], closest[:, 1]) < self.radius_m


def polygon_area_m2(vertices: np.ndarray) -> float:
    """Signed shoelace area of an (n, 2) polygon (positive for counter-clockwise in (n, e))."""
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _segments_cross(a, b, c, d) -> bool:
    """Do closed segments ab and cd intersect (including touching)?"""

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    def on_seg(p, q, r):
        return min(p[0], r[0]) <= q[0] <= max(p[0], r[0]) and min(p[1], r[1]) <= q[1] <= max(
            p[1], r[1]
        )

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return True
    return (
        (o1 == 0 and on_seg(a, c, b))
        or (o2 == 0 and on_seg(a, d, b))
        or (o3 == 0 and on_seg(c, a, d))
        or (o4 == 0 and on_seg(c, b, d))
    )


def polygon_is_simple(vertices) -> bool:
    """True when no two non-adjacent edges of the closed polygon touch or cross."""
    v = [tuple(map(float, p)) for p in vertices]
    n = len(v)
    edges = [(v[i], v[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # adjacent edges share a vertex
            if _segments_cross(*edges[i], *edges[j]):
                return False
    return True


@dataclass(frozen=True)
class PolygonZone:
    """A simple-polygon no-fly zone, vertices ((north_m, east_m), ...) in order, not closed."""

    vertices_ne_m: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices_ne_m, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise ValueError("PolygonZone.vertices_ne_m needs at least 3 (north, east) pairs")
        if not np.all(np.isfinite(v)):
            raise ValueError("PolygonZone.vertices_ne_m must be finite")

    @property
    def vertices(self) -> np.ndarray:
        """(n, 2) array of the vertices."""
        return np.asarray(self.vertices_ne_m, dtype=float)

    @property
    def bounding_disc(self) -> tuple[float, float, float]:
        """(north_m, east_m, radius_m): a disc about the vertex mean holding every vertex."""
        v = self.vertices
        centre = v.mean(axis=0)
        return (centre[0], centre[1], np.sqrt(((v - centre) ** 2).sum(1)).max())

    @property
    def bbox(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): the zone's (north, east) bounding box."""
        v = self.vertices
        return v.min(axis=0), v.max(axis=0)

    def clearance_m(self, points) -> np.ndarray:
        """Signed distance (...,) from the boundary, negative inside."""
        p = _points(points)
        return polygon_clearance_m(p.reshape(-1, 2), self.vertices).reshape(p.shape[:-1])

    def contains(self, points) -> np.ndarray:
        """(...,) bool: strictly inside (more than ``BOUNDARY_TOL_M`` from the boundary)."""
        return self.clearance_m(points) < -BOUNDARY_TOL_M

    def segments_enter(self, a, b) -> np.ndarray:
        """(N,) bool: does the open segment a[i]-b[i] ((N, 2) each) hold a point inside?

        Exact: the segment is cut where it crosses the polygon's edges, and the midpoint of
        each piece between two distinct cuts is tested.
        """
        a, b = _points(a), _points(b)
        p = self.vertices[None, :, :]
        pq = np.roll(self.vertices, -1, axis=0)[None, :, :] - p
        ab = (b - a)[:, None, :]
        ap = p - a[:, None, :]
        den = ab[..., 0] * pq[..., 1] - ab[..., 1] * pq[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (ap[..., 0] * pq[..., 1] - ap[..., 1] * pq[..., 0]) / den
            u = (ap[..., 0] * ab[..., 1] - ap[..., 1] * ab[..., 0]) / den
        cut = (den != 0) & (s >= 0.0) & (s <= 1.0) & (u >= 0.0) & (u <= 1.0)
        ends = np.tile([0.0, 1.0], (len(a), 1))
        params = np.sort(np.concatenate([ends, np.where(cut, s, np.nan)], axis=1), axis=1)
        s0, s1 = params[:, :-1], params[:, 1:]
        piece = s1 > s0  # False for repeated cuts and the NaN padding
        mids = a[:, None, :] + (0.5 * (s0 + s1))[..., None] * (b - a)[:, None, :]
        inside = np.zeros(piece.shape, dtype=bool)
        inside[piece] = self.contains(mids[piece])
        return inside.any(axis=1)


Zone = CircleZone | PolygonZone


def _zone_from_spec(spec: object) -> Zone:
    if isinstance(spec, CircleZone | PolygonZone):
        return spec
    if isinstance(spec, tuple) and spec and spec[0] == "circle":
        _, n, e, r = spec
        return CircleZone(float(n), float(e), float(r))
    if isinstance(spec, tuple) and spec and spec[0] == "polygon":
        return PolygonZone(tuple((float(n), float(e)) for n, e in spec[1]))
    if hasattr(spec, "radius_m"):
        return CircleZone(float(spec.north_m), float(spec.east_m), float(spec.radius_m))
    if hasattr(spec, "vertices_ne_m"):
        return PolygonZone(tuple((float(n), float(e)) for n, e in spec.vertices_ne_m))
    raise ValueError(f"cannot interpret {spec!r} as a circle or polygon zone")


@dataclass(frozen=True)
class ZoneSet:
    """The no-fly zones together: signed distance to the nearest one, inflated violation.

    Built once (:meth:`from_specs`), immutable; queries take points of any leading shape
    (..., 2) and evaluate all of them against every zone in one numpy pass per zone.
    """

    zones: tuple[Zone, ...] = ()  # stored circles first, then polygons, each in the given order
    # derived once: (C, 3) circles, (V, 2) polygon vertices, (Z, 3) bounding discs
    # (north, east, radius; circles first, then polygons)
    circles: np.ndarray = field(init=False, repr=False, compare=False)
    polygons: tuple[np.ndarray, ...] = field(init=False, repr=False, compare=False)
    bounds: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        circles = [z for z in self.zones if isinstance(z, CircleZone)]
        polygons = [z for z in self.zones if isinstance(z, PolygonZone)]
        discs = [z.bounding_disc for z in circles + polygons]
        object.__setattr__(self, "zones", tuple(circles + polygons))
        object.__setattr__(
            self, "circles", np.asarray([c.bounding_disc for c in circles], float).reshape(-1, 3)
        )
        object.__setattr__(self, "polygons", tuple(p.vertices for p in polygons))
        object.__setattr__(self, "bounds", np.asarray(discs, dtype=float).reshape(-1, 3))

    @staticmethod
    def from_specs(specs: Iterable[object]) -> ZoneSet:
        """Zones from :class:`CircleZone` / :class:`PolygonZone`, look-alikes (``north_m,
        east_m, radius_m`` or ``vertices_ne_m``) or tuples ``("circle", n, e, r)`` /
        ``("polygon", [(n, e), ...])``; ``ValueError`` naming the index otherwise."""
        zones = []
        for i, spec in enumerate(specs):
            try:
                zones.append(_zone_from_spec(spec))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"zones[{i}]: {exc}") from None
        return ZoneSet(tuple(zones))

    def __len__(self) -> int:
        return len(self.zones)

    def signed_distance(self, points_m, *, within_m: float = np.inf) -> np.ndarray:
        """Signed distance (...,) to the nearest zone boundary, negative inside; +inf with no
        zones.

        A polygon is evaluated exactly only at points within ``within_m`` of its bounding disc;
        elsewhere the distance is reported as the (smaller) distance to that disc, which is
        at least ``within_m`` - so values below ``within_m`` are always exact.
        """
        pts = np.asarray(points_m, dtype=float)
        flat = pts.reshape(-1, 2)
        out = np.full(flat.shape[0], np.inf)
        n_c = len(self.circles)
        for k, (n, e, r) in enumerate(self.bounds):
            d_disc = circle_clearance_m(flat, n, e, r)
            if k < n_c:
                np.minimum(out, d_disc, out=out)
                continue
            near = d_disc < within_m
            if near.any():
                d_disc[near] = polygon_clearance_m(flat[near], self.polygons[k - n_c])
            np.minimum(out, d_disc, out=out)
        return out.reshape(pts.shape[:-1])

    def violation(self, points_m, inflate_m: float) -> np.ndarray:
        """``inflate_m - signed_distance`` (...,): > 0 inside a zone inflated by inflate_m."""
        return inflate_m - self.signed_distance(points_m, within_m=inflate_m + 1.0)

    def near(self, points_m, within_m: float) -> bool:
        """True if any zone comes within ``within_m`` of any of the points (..., 2)."""
        if len(self) == 0:
            return False
        return bool(np.min(self.signed_distance(points_m, within_m=within_m + 1.0)) < within_m)
