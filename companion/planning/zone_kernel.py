"""Compiled no-fly-zone violation for the planner's population evaluation (numba).

Input: points (P, 2) and a :class:`mission.zones.ZoneSet`'s arrays (bounding discs, circles
first; polygon vertices concatenated, with each polygon's first row). Output:
``inflate_m - signed distance to the nearest zone`` per point, what
:meth:`mission.zones.ZoneSet.violation` returns, computed the same way: the distance to each
circle; for a polygon the distance to its bounding disc, replaced by the exact signed distance
(nearest edge, even-odd rule for the sign) where that is under ``inflate_m + 1``; the minimum
over zones. Same operations in the same order as the numpy code (NaN propagates through the
minimum as numpy's does), so the same bits; the tests hold it to ``ZoneSet.violation``.
State: none. The numpy form evaluates every polygon edge against every near point with
(P, V) temporaries per zone and population; this is one pass.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mission.zones import ZoneSet

__all__ = ["zone_arrays", "zone_violation"]


def zone_arrays(zones: ZoneSet) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """(bounding discs (Z, 3), number of circles, polygon vertices (V, 2), polygon starts
    (n_poly + 1,)) of ``zones``, contiguous float64 / int64, for :func:`zone_violation`.
    Kept on the (immutable) ZoneSet after the first call."""
    cached = zones.__dict__.get("_kernel_arrays")
    if cached is not None:
        return cached
    polys = zones.polygons
    starts = np.zeros(len(polys) + 1, dtype=np.int64)
    if polys:
        starts[1:] = np.cumsum([len(v) for v in polys])
        verts = np.ascontiguousarray(np.concatenate(polys), dtype=float)
    else:
        verts = np.zeros((0, 2))
    bounds = np.ascontiguousarray(zones.bounds, dtype=float).reshape(-1, 3)
    out = (bounds, len(zones.circles), verts, starts)
    object.__setattr__(zones, "_kernel_arrays", out)
    return out


@njit(cache=True)
def _min(out, d):
    """numpy's minimum of two floats: NaN if either is NaN."""
    if out != out or d != d:
        return math.nan
    return d if d < out else out


@njit(cache=True)
def _polygon(qn, qe, verts, lo, hi):
    """Signed distance from (qn, qe) to the polygon verts[lo:hi] (mission.zones'
    polygon_clearance_m for one point). Only reached for a finite point (a NaN or infinite
    one is not within any bounding disc), so every term is finite."""
    best = math.inf
    crossings = 0
    for j in range(lo, hi):
        k = j + 1 if j + 1 < hi else lo
        an, ae = verts[j, 0], verts[j, 1]
        bn, be = verts[k, 0], verts[k, 1]
        abn, abe = bn - an, be - ae
        aqn, aqe = qn - an, qe - ae
        ab2 = max(abn * abn + abe * abe, 1e-12)
        t = (aqn * abn + aqe * abe) / ab2
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
        dx = aqn - t * abn
        dy = aqe - t * abe
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
        if (an > qn) != (bn > qn):
            den = bn - an if bn != an else 1.0
            if qe < ae + (qn - an) * (be - ae) / den:
                crossings += 1
    dist = math.sqrt(best)
    return -dist if crossings % 2 == 1 else dist


@njit(cache=True)
def zone_violation(points, inflate_m, bounds, n_circles, verts, starts):
    """``inflate_m - signed distance`` (P,) at points (P, 2) (module docstring); a point
    with no zones gets -inf."""
    within = inflate_m + 1.0
    n = points.shape[0]
    out = np.empty(n)
    for p in range(n):
        qn, qe = points[p, 0], points[p, 1]
        d = math.inf
        for z in range(bounds.shape[0]):
            dn = qn - bounds[z, 0]
            de = qe - bounds[z, 1]
            disc = math.sqrt(dn * dn + de * de) - bounds[z, 2]
            if z >= n_circles and disc < within:
                k = z - n_circles
                disc = _polygon(qn, qe, verts, starts[k], starts[k + 1])
            d = _min(d, disc)
        out[p] = inflate_m - d
    return out
