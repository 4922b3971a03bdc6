"""Compiled guidance (numba): the vector field's closest point, field and turn-rate command,
and the kinematic loop's stretch of 50 Hz steps between two replans.

Input: a :class:`companion.guidance.vector_field.PathTable`'s arrays (points (M, 2), segment
vectors (M - 1, 2) and their squared lengths floored at 1e-12, unit tangents (M, 2), arc
length (M,)), the aircraft's position and course and the :class:`GuidanceParams` as scalars;
:func:`fly` also the Dubins aircraft's airspeed and turn limit. Output: scalars (and, for
:func:`fly`, the rows it fills in). State: none; the closest-segment hint is passed in and
returned (-1: no hint, search the whole table).

The maths is ``vector_field``'s (its module docstring): the closest point searched first in a
small window around the hint (``NEAR_WINDOW`` segments each side), then in the full window
(``window`` each side) when an edge of the small one won, then globally when an edge of the
full one won; the field from the distance, the normal and the tangent at the closest point;
the commanded course, its feed-forward rate over ``dt_ff_s`` and the saturated turn rate.
:func:`fly` adds ``companion.sim.dubins``' exact arc integration of each step.

Floating point: IEEE double arithmetic in the order written, without fast-math, and the C
library's ``atan``, ``atan2``, ``hypot``, ``sin`` and ``cos`` (what :mod:`math` calls), so
the results are those of the same formulas written on Python floats; the tests hold this
module to such a reference bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["NEAR_WINDOW", "closest", "field", "command", "dubins", "fly", "table_arrays"]

NEAR_WINDOW = 6  # segments each side searched first around the hint (2 m apart: +-12 m)
TWO_OVER_PI = 2.0 / math.pi
TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _wrap(a):
    """Angle to [-pi, pi) (Python's float modulo)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True)
def _argmin(points, ab, ab2, qx, qy, lo, hi):
    """Closest point to (qx, qy) over segments [lo, hi) (hi > lo): (segment, fraction, x, y);
    the first of equal distances wins."""
    best, jb, fb, xb, yb = 0.0, lo, 0.0, 0.0, 0.0
    for j in range(lo, hi):
        ax, ay = points[j, 0], points[j, 1]
        bx, by = ab[j, 0], ab[j, 1]
        f = ((qx - ax) * bx + (qy - ay) * by) / ab2[j]
        f = 0.0 if f < 0.0 else (1.0 if f > 1.0 else f)
        cx = ax + f * bx
        cy = ay + f * by
        dx, dy = cx - qx, cy - qy
        d2 = dx * dx + dy * dy
        if j == lo or d2 < best:
            best, jb, fb, xb, yb = d2, j, f, cx, cy
    return jb, fb, xb, yb


@njit(cache=True)
def closest(points, ab, ab2, tangents, arc, qx, qy, hint, window):
    """(segment i, fraction, closest x, y, unit tangent x, y, arc_m) of the point of the
    polyline closest to (qx, qy); ``hint`` < 0 searches globally (module docstring)."""
    n_seg = points.shape[0] - 1
    done = False
    if hint >= 0 and window > NEAR_WINDOW:
        lo, hi = max(0, hint - NEAR_WINDOW), min(n_seg, hint + NEAR_WINDOW)
        if hi > lo:
            k, f, cx, cy = _argmin(points, ab, ab2, qx, qy, lo, hi)
            done = not ((k == lo and lo > 0) or (k == hi - 1 and hi < n_seg))
    if not done:
        if hint < 0:
            lo, hi = 0, n_seg
        else:
            lo, hi = max(0, hint - window), min(n_seg, hint + window)
        k, f, cx, cy = _argmin(points, ab, ab2, qx, qy, lo, hi)
        if hint >= 0 and ((k == lo and lo > 0) or (k == hi - 1 and hi < n_seg)):
            k, f, cx, cy = _argmin(points, ab, ab2, qx, qy, 0, n_seg)  # the edge won
    ux = (1.0 - f) * tangents[k, 0] + f * tangents[k + 1, 0]
    uy = (1.0 - f) * tangents[k, 1] + f * tangents[k + 1, 1]
    norm = max(math.sqrt(ux * ux + uy * uy), 1e-12)
    return k, f, cx, cy, ux / norm, uy / norm, arc[k] + f * (arc[k + 1] - arc[k])


@njit(cache=True)
def field(points, ab, ab2, tangents, arc, px, py, k_f, fade_m, open_end, hint):
    """Phi / airspeed (x, y), the distance D to the path, the arc of the closest point and
    its segment at (px, py)."""
    i, _, cx, cy, tx, ty, s = closest(points, ab, ab2, tangents, arc, px, py, hint, 30)
    dx = cx - px
    dy = cy - py
    dist = math.hypot(dx, dy)
    nx, ny = (dx / dist, dy / dist) if dist > 1e-9 else (0.0, 0.0)
    g = TWO_OVER_PI * math.atan(k_f * dist)
    h = math.sqrt(max(1.0 - g * g, 0.0))
    alpha = 1.0
    if open_end and fade_m > 0:
        alpha = min(max((arc[arc.shape[0] - 1] - s) / fade_m, 0.0), 1.0)
    ah = alpha * h
    fx = g * nx + ah * tx
    fy = g * ny + ah * ty
    norm = math.hypot(fx, fy)
    if norm < 1e-9:
        return tx, ty, dist, s, i
    return fx / norm, fy / norm, dist, s, i


@njit(cache=True)
def command(points, ab, ab2, tangents, arc, px, py, course, v, k_f, k_psi, kappa_max,
            fade_m, dt_ff, open_end, hint):  # fmt: skip
    """(Phi north, east in m/s, commanded course psi_r, saturated turn rate, D, arc of p*,
    segment of p*) for an aircraft at (px, py) flying ``course`` at airspeed ``v``."""
    fx, fy, dist, s, i = field(points, ab, ab2, tangents, arc, px, py, k_f, fade_m, open_end, hint)
    phx, phy = v * fx, v * fy
    psi_r = math.atan2(phy, phx)
    lead = v * dt_ff
    ax = px + lead * math.cos(course)
    ay = py + lead * math.sin(course)
    gx, gy, _, _, _ = field(points, ab, ab2, tangents, arc, ax, ay, k_f, fade_m, open_end, i)
    psi_r_dot = _wrap(math.atan2(v * gy, v * gx) - psi_r) / dt_ff
    omega = psi_r_dot + k_psi * _wrap(psi_r - course)
    limit = v * kappa_max
    omega = min(max(omega, -limit), limit)
    return phx, phy, psi_r, omega, dist, s, i


@njit(cache=True)
def dubins(north, east, course, turn_rate, dt, v, max_rate):
    """One exact arc step of the Dubins aircraft: (north, east, course in [-pi, pi)); a
    non-finite command flies straight, the command saturates at ``max_rate``."""
    w = turn_rate if math.isfinite(turn_rate) else 0.0
    w = min(max(w, -max_rate), max_rate)
    if abs(w) < 1e-9:
        dn = v * dt * math.cos(course)
        de = v * dt * math.sin(course)
    else:
        psi1 = course + w * dt
        dn = v / w * (math.sin(psi1) - math.sin(course))
        de = -v / w * (math.cos(psi1) - math.cos(course))
    return north + dn, east + de, _wrap(course + w * dt)


@njit(cache=True)
def fly(points, ab, ab2, tangents, arc, north, east, course, hint, k0, k1, dt, v, k_f, k_psi,
        kappa_max, fade_m, dt_ff, open_end, dubins_v, dubins_max_rate, own_rows,
        course_rows):  # fmt: skip
    """Steps k0 .. k1 - 1 of the closed loop on one path: each step's guidance command flown
    for ``dt`` by the Dubins aircraft. Rows k0 + 1 .. k1 - 1 of ``own_rows`` (north, east) and
    ``course_rows`` get the state at the start of their step (row k0 is the caller's).
    Returns (north, east, course) at step k1, the last hint and the largest distance to the
    path over the stretch."""
    far = 0.0
    for k in range(k0, k1):
        if k > k0:
            own_rows[k, 0] = north
            own_rows[k, 1] = east
            course_rows[k] = course
        out = command(points, ab, ab2, tangents, arc, north, east, course, v, k_f, k_psi,
                      kappa_max, fade_m, dt_ff, open_end, hint)  # fmt: skip
        hint = out[6]
        far = max(far, out[4])
        north, east, course = dubins(north, east, course, out[3], dt, dubins_v, dubins_max_rate)
    return north, east, course, hint, far


@njit(cache=True)
def table_arrays(points, tangents):
    """A path table's derived arrays from points (M, 2) and raw tangents (M, 2): (unit
    tangents, arc (M,), segment vectors (M - 1, 2), their squared lengths floored at 1e-12).
    A tangent of length <= 1e-12 (or a NaN component) is replaced, component by component,
    by the direction of the segment to the next point (the last point's: its segment in)."""
    m = points.shape[0]
    ab = np.empty((m - 1, 2))
    ab2 = np.empty(m - 1)
    seg_t = np.empty((m, 2))
    arc = np.empty(m)
    arc[0] = 0.0
    for j in range(m - 1):
        bx = points[j + 1, 0] - points[j, 0]
        by = points[j + 1, 1] - points[j, 1]
        ab[j, 0], ab[j, 1] = bx, by
        s2 = bx * bx + by * by
        ab2[j] = max(s2, 1e-12)
        length = math.sqrt(s2)
        arc[j + 1] = arc[j] + length
        den = max(length, 1e-12)
        seg_t[j, 0], seg_t[j, 1] = bx / den, by / den
    seg_t[m - 1, 0], seg_t[m - 1, 1] = seg_t[m - 2, 0], seg_t[m - 2, 1]
    unit = np.empty((m, 2))
    for j in range(m):
        tx, ty = tangents[j, 0], tangents[j, 1]
        norm = math.sqrt(tx * tx + ty * ty)
        if norm > 1e-12:
            den = max(norm, 1e-12)
            ux, uy = tx / den, ty / den
        else:
            ux, uy = math.nan, math.nan
        unit[j, 0] = seg_t[j, 0] if math.isnan(ux) else ux
        unit[j, 1] = seg_t[j, 1] if math.isnan(uy) else uy
    return unit, arc, ab, ab2
