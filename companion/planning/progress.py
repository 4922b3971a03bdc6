"""Mission progress and the cut point: which leg, which waypoint next, where to cut the curve.

Inputs: the mission's waypoints and offline legs (one curve per leg), then per replan the
aircraft's (north_m, east_m) position and how far ahead the plan takes effect (airspeed x
t_s). Output: the current curve (from the last cut point to the leg's goal, or None on the
final approach), the committed pieces behind it, the whole path for guidance and the flags of
what happened ("waypoint_reached", "mission_complete", "leg_advanced", "final_approach",
"leg_resync", "rejoined").
State: the leg, the next waypoint, the current curve and its :class:`CurveTable`, whether its
curvature and zone constraints are known to hold. Deterministic; no clock, no randomness.

The planner keeps a :class:`CurveTable` of its own beside guidance's
:class:`companion.guidance.vector_field.PathTable`: the guidance table is the whole path
re-sampled every 2 m with unit tangents, for the closest point at 50 Hz; the planner's table
samples the one curve being optimised at curve parameters ``s``, because cutting needs the
parameter at an arc length (the split is a knot insertion at ``s``), an accepted curve's
table comes for free from the optimiser's own samples, and the traffic check uses the same
raw derivatives as the optimisation problem.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from companion.planning.initial_path import LegPlan, refine, straight_leg
from companion.planning.kernels import np_clip_scalar
from companion.planning.nurbs import NurbsCurve
from companion.state import Waypoint

__all__ = ["CurveTable", "MissionProgress", "joined", "join_index"]

PROJECTION_WINDOW_M = 250.0


# The per-replan cut (projection, parameter at an arc length, the table of the tail) works on a
# few hundred samples; as numpy expressions each step is a dozen calls on small arrays. The
# kernels below are the same IEEE operations in the same order, one compiled pass each (no
# fast-math), so the results are the same bits; the tests hold them to the numpy forms.


def _floats(a: object) -> np.ndarray:
    """``a`` as a float64 array (no copy when it is one): what the kernels compile for."""
    return a if type(a) is np.ndarray and a.dtype == np.float64 else np.asarray(a, dtype=float)


@njit(cache=True)
def _project_kernel(points, arc, window_m, px, py):
    """The nearest segment point over the first ``window_m`` of a table: ``(k, f_0, a_0, arc
    at it)``, k the segment (first minimum of the squared distance, a NaN first), f_0 the
    first segment's fraction (clipped to [0, 1]) and a_0 its along-segment product."""
    m = arc.shape[0]
    lo, hi = 0, m  # np.searchsorted(arc, window_m) (side "left"; NaN after everything)
    while lo < hi:
        mid = (lo + hi) // 2
        if arc[mid] < window_m or (window_m != window_m and arc[mid] == arc[mid]):
            lo = mid + 1
        else:
            hi = mid
    n = min(max(2, lo + 1), m)
    k = -1
    best = 0.0
    fk = 0.0
    f0 = 0.0
    num0 = 0.0
    for i in range(n - 1):
        ax = points[i, 0]
        ay = points[i, 1]
        bx = points[i + 1, 0] - ax
        by = points[i + 1, 1] - ay
        den = 0.0
        den += bx * bx
        den += by * by
        if not (den >= 1e-12 or den != den):  # np.maximum(den, 1e-12)
            den = 1e-12
        num = 0.0  # numpy's sums start from +0.0
        num += (px - ax) * bx
        num += (py - ay) * by
        f = np_clip_scalar(num / den, 0.0, 1.0)
        if i == 0:
            f0 = f
            num0 = num
        dx = ax + f * bx - px
        dy = ay + f * by - py
        d2 = 0.0
        d2 += dx * dx
        d2 += dy * dy
        if d2 != d2:  # argmin: the first NaN
            k = i
            fk = f
            break
        if k < 0 or d2 < best:
            k = i
            best = d2
            fk = f
    return k, f0, num0, arc[k] + fk * (arc[k + 1] - arc[k])


@njit(cache=True)
def _interp_kernel(x, xp, fp):
    """``np.interp(x, xp, fp)`` of one float, numpy's formula (xp increasing, len >= 2)."""
    n = xp.shape[0]
    if x != x:
        return x
    lo, hi = 0, n  # bisect_right(xp, x)
    while lo < hi:
        mid = (lo + hi) // 2
        if x >= xp[mid]:
            lo = mid + 1
        else:
            hi = mid
    j = lo - 1
    if j == -1:
        return fp[0]
    if j >= n - 1:
        return fp[n - 1]
    if xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    res = slope * (x - xp[j]) + fp[j]
    if res != res:
        res = slope * (x - xp[j + 1]) + fp[j + 1]
        if res != res and fp[j] == fp[j + 1]:
            res = fp[j]
    return res


@njit(cache=True)
def _arc_into(points, arc):
    """``arc`` (m,) = 0, then the cumulative sum of the segment lengths of ``points`` (m, d)
    (each the square root of the summed squared coordinate differences)."""
    m, d = points.shape
    if m:
        arc[0] = 0.0
    acc = 0.0
    for i in range(m - 1):
        q = 0.0  # numpy's sums start from +0.0
        for c in range(d):
            v = points[i + 1, c] - points[i, c]
            q += v * v
        acc = math.sqrt(q) if i == 0 else acc + math.sqrt(q)
        arc[i + 1] = acc


@njit(cache=True)
def _arc_kernel(points):
    arc = np.empty(points.shape[0])
    _arc_into(points, arc)
    return arc


@njit(cache=True)
def _after_cut_kernel(s, points, tangents, s_cut, cp):
    """The samples of the tail beyond ``s_cut`` (``CurveTable.after_cut``): s', points,
    tangents (the tail's start in front, ``cp`` its first two control points) and arc."""
    thr = s_cut + 1e-12
    m = s.shape[0]
    d = points.shape[1]
    dt = tangents.shape[1]
    cnt = 0
    for i in range(m):
        if s[i] > thr:
            cnt += 1
    s_new = np.empty(cnt + 1)
    pts = np.empty((cnt + 1, d))
    tan = np.empty((cnt + 1, dt))
    s_new[0] = 0.0
    for c in range(d):
        pts[0, c] = cp[0, c]
    for c in range(dt):
        tan[0, c] = cp[1, c] - cp[0, c]
    den = 1.0 - s_cut
    j = 1
    for i in range(m):
        if s[i] > thr:
            s_new[j] = (s[i] - s_cut) / den
            for c in range(d):
                pts[j, c] = points[i, c]
            for c in range(dt):
                tan[j, c] = tangents[i, c]
            j += 1
    arc = np.empty(cnt + 1)
    _arc_into(pts, arc)
    return s_new, pts, tan, arc


def joined(a: NurbsCurve, b: NurbsCurve) -> NurbsCurve:
    """``a`` then ``b`` as one curve (``a`` ends where ``b`` starts, both clamped, of one
    degree p): the control polygons share the join point, the knot vectors are scaled into
    [0, t] and [t, 1] (t: ``a``'s share of the two control polygons' lengths) and meet in a
    knot of multiplicity p, so the curve passes through the join point and each piece keeps
    its shape; ``b``'s weights are scaled to meet ``a``'s there (the same rational curve)."""
    p = a.degree
    Pa = np.asarray(a.control_points, dtype=float)
    Pb = np.asarray(b.control_points, dtype=float)
    la = float(np.linalg.norm(np.diff(Pa[:, :2], axis=0), axis=1).sum())
    lb = float(np.linalg.norm(np.diff(Pb[:, :2], axis=0), axis=1).sum())
    t = la / max(la + lb, 1e-9)
    U = np.concatenate([np.asarray(a.knots)[:-1] * t, t + np.asarray(b.knots)[p + 1 :] * (1 - t)])
    U[-(p + 1) :] = 1.0
    wb = np.asarray(b.weights, dtype=float) * (float(a.weights[-1]) / float(b.weights[0]))
    P = np.vstack([Pa, Pb[1:, : Pa.shape[1]]])
    return NurbsCurve(P, np.concatenate([a.weights, wb[1:]]), p, U)


def join_index(curve: NurbsCurve) -> int | None:
    """The control point a :func:`joined` curve passes through at its join (an interior knot
    of multiplicity >= the degree), or None when it has no such knot."""
    U = np.asarray(curve.knots)
    p = curve.degree
    inner = U[p + 1 : U.shape[0] - p - 1]
    if inner.shape[0] < p:
        return None
    same = inner[p - 1 :] == inner[: inner.shape[0] - p + 1]
    if not same.any():
        return None
    return int(np.argmax(same)) + p  # first of the p equal knots is U[k], k = p + 1 + i


@dataclass(frozen=True)
class CurveTable:
    """One curve sampled: parameters s (m,), points (m, 2), arc length (m,) from s = 0 and
    derivatives dC/ds (m, 2)."""

    s: np.ndarray
    points_m: np.ndarray
    arc_m: np.ndarray
    tangents: np.ndarray

    @staticmethod
    def of_curve(curve: NurbsCurve, n: int = 257) -> CurveTable:
        """``n`` samples uniform in the parameter."""
        s = np.linspace(0.0, 1.0, n)
        return CurveTable.from_samples(s, curve.evaluate(s)[:, :2], curve.derivative(s)[:, :2])

    @staticmethod
    def from_samples(s: np.ndarray, points_m: np.ndarray, tangents: np.ndarray) -> CurveTable:
        """From samples already evaluated (e.g. the optimisation problem's): the arc length
        is the cumulative sum of the segment lengths."""
        return CurveTable(s, points_m, _arc_kernel(_floats(points_m)), tangents)

    @property
    def length_m(self) -> float:
        return float(self.arc_m[-1])

    def param_at(self, arc_m: float) -> float:
        """The curve parameter at an arc length (linear between samples; ``np.interp``)."""
        if self.arc_m.shape[0] < 2:
            return float(np.interp(arc_m, self.arc_m, self.s))
        return float(_interp_kernel(float(arc_m), _floats(self.arc_m), _floats(self.s)))

    def after_cut(self, s_cut: float, tail: NurbsCurve) -> CurveTable:
        """The table of ``tail`` (the curve split at ``s_cut``) from this one, without
        re-evaluating: same geometry, s' = (s - s_cut) / (1 - s_cut)."""
        s_new, pts, tan, arc = _after_cut_kernel(
            _floats(self.s),
            _floats(self.points_m),
            _floats(self.tangents),
            float(s_cut),
            tail.control_points[:2, :2],
        )
        return CurveTable(s_new, pts, arc, tan)

    def project(self, pos: np.ndarray, window_m: float = PROJECTION_WINDOW_M) -> float:
        """Arc length (m) of the point closest to ``pos``, searched only over the first
        ``window_m``: the aircraft is near the last cut point, and a global search would jump
        ahead wherever the path comes back near itself (a loop). Negative (the along-track
        distance) when the aircraft is behind the curve's start, so that a cut computed from
        it waits for the aircraft instead of running ahead of it at airspeed."""
        if self.arc_m.shape[0] < 2:
            raise ValueError("a table needs two samples to project onto")
        k, f0, along0, arc = _project_kernel(
            _floats(self.points_m),
            _floats(self.arc_m),
            float(window_m),
            float(pos[0]),
            float(pos[1]),
        )
        if k == 0 and f0 <= 0.0:  # behind the start (every step: the cut is ahead of it)
            b = self.points_m[1] - self.points_m[0]  # np.linalg.norm(b) is sqrt(b.dot(b))
            return float(min(0.0, along0 / max(math.sqrt(b.dot(b)), 1e-9)))
        return float(arc)


class MissionProgress:
    """Where the aircraft is in the mission and the curve it follows (module docstring)."""

    def __init__(
        self, waypoints: Sequence[Waypoint], legs: Sequence[LegPlan], runout: NurbsCurve | None
    ) -> None:
        self.waypoints = tuple(waypoints)
        self.legs = list(legs)
        self.runout = runout
        self.leg_tables = [CurveTable.of_curve(leg.curve) for leg in self.legs]
        self.leg = 0
        self.next_waypoint = 1
        self.mission_complete = False
        self.tail: NurbsCurve | None = self.legs[0].curve  # the current curve
        self.head: tuple[NurbsCurve, ...] = ()  # committed pieces behind the cut
        self.table = self.leg_tables[0]
        self.static_ok = self.legs[0].feasible  # curvature and zones hold on the current curve
        self.rejoining = False  # since the last rejoin, until the leg's goal: see ``path``
        self._past_goal: NurbsCurve | None = None  # the straight on past it meanwhile
        self.via: int | None = None  # the waypoint the current curve passes through (span)
        # per waypoint and leg, fixed for the mission: position (2,), goal direction (2,)
        self._wp_pos = [wp.position_m for wp in self.waypoints]
        self._goal_dir = [
            np.array([np.cos(leg.yaw_goal_rad), np.sin(leg.yaw_goal_rad)]) for leg in self.legs
        ]

    @property
    def goal_pose(self) -> tuple[np.ndarray, float]:
        """The current leg's goal: position (2,) and yaw (rad)."""
        return self.waypoints[self.leg + 1].position_m, self.legs[self.leg].yaw_goal_rad

    def update_reached(self, pos: np.ndarray, flags: set[str]) -> None:
        """Count waypoints reached: within the acceptance radius, or passed (beyond the
        waypoint along its leg's goal yaw) once the cut point is on a later leg."""
        while self.next_waypoint < len(self.waypoints):
            wp = self.waypoints[self.next_waypoint]
            d = pos - self._wp_pos[self.next_waypoint]
            near = np.hypot(d[0], d[1]) <= wp.acceptance_radius_m
            # passed: along the goal yaw beyond it (the dot product only where it decides)
            passed = (
                not near
                and self.leg >= self.next_waypoint
                and self.via != self.next_waypoint
                and float(np.dot(d, self._goal_dir[self.next_waypoint - 1])) >= 0.0
            )
            if not (near or passed):
                return
            self.next_waypoint += 1
            flags.add("waypoint_reached")
            if self.next_waypoint >= len(self.waypoints):
                self.mission_complete = True
                flags.add("mission_complete")
                return
            if self.next_waypoint >= self.leg + 3:
                self._resync(flags)

    def off_path_m(self, pos: np.ndarray) -> float:
        """How far the aircraft is from the point of the current curve it projects onto (the
        windowed projection of :meth:`CurveTable.project`); behind the curve's start, from the
        straight line the curve starts along (an aircraft that is only late, on that line, is
        where the curve expects it: the cut waits for it)."""
        arc = self.table.project(pos)
        arc_m, pts = self.table.arc_m, self.table.points_m
        if arc < 0.0:
            b = pts[1] - pts[0]
            d = pos - pts[0]
            return float(abs(d[0] * b[1] - d[1] * b[0]) / max(math.hypot(b[0], b[1]), 1e-9))
        on = np.array([np.interp(arc, arc_m, pts[:, i]) for i in range(2)])
        d = pos - on
        return float(np.hypot(d[0], d[1]))

    def rejoin(
        self, pos: np.ndarray, course_rad: float, min_turn_radius_m: float, flags: set[str]
    ) -> None:
        """The aircraft is off the current curve (:meth:`off_path_m`): it was somewhere else
        when the curve took effect (a planner built from a pose that was stale by then, or
        an aircraft that circled on while the planner was busy), or it flew a way the curve
        does not (cut across a loop). Following the curve from where the projection holds
        would keep the cut behind an aircraft that guidance has taken elsewhere -- it can
        take it along the next leg past a waypoint it never reaches. So the current curve
        becomes a fresh direct one from the aircraft (position, course) to the next waypoint
        not yet reached, with that leg's goal yaw; its curvature and zones are not known to
        hold, so the next searches shape it ("rejoined"). Nothing behind it is kept, and
        until the cut reaches the leg's goal the path for guidance goes on straight past the
        goal on its yaw for two turn radii instead of along the next leg (``path``)."""
        if self.via is None:
            self.leg = max(self.leg, self.next_waypoint - 1)
        else:  # spanned: back to the leg whose goal is the waypoint not yet reached
            self.leg, self.via = self.next_waypoint - 1, None
        goal, yaw = self.goal_pose
        self.tail = straight_leg(pos, course_rad, goal, yaw, min_turn_radius_m)
        along = np.linspace(0.0, 2.0 * min_turn_radius_m, 4)[:, None]
        self._past_goal = NurbsCurve(goal + along * [math.cos(yaw), math.sin(yaw)], np.ones(4), 3)
        self.table = CurveTable.of_curve(self.tail)
        self.static_ok = False
        self.head = ()
        self.rejoining = True
        flags.add("rejoined")

    def _resync(self, flags: set[str]) -> None:
        """The aircraft has reached the end of the leg after the current one while the cut
        stayed behind (guidance flies the next leg's piece too, and a projection can hold in a
        loop of an accepted curve the aircraft has left): the planner's leg never lags the
        waypoints reached, so continue on the leg from the last waypoint reached
        ("leg_resync"); nothing behind it is kept."""
        self.leg = self.next_waypoint - 1
        self.tail = self.legs[self.leg].curve
        self.table = self.leg_tables[self.leg]
        self.static_ok = self.legs[self.leg].feasible
        self.head = ()
        self.rejoining = False
        self.via = None
        flags.update(("leg_advanced", "leg_resync"))

    def cut(self, pos: np.ndarray, ahead_m: float, flags: set[str]) -> None:
        """Move the cut point to ``ahead_m`` beyond the aircraft's projection and split the
        curve there (exact knot insertion); the piece behind joins the committed head.
        Passing a leg's end moves on to the next leg's offline curve ("leg_advanced"); passing
        the last one leaves no current curve ("final_approach")."""
        arc_cut = self.table.project(pos) + ahead_m
        head: list[NurbsCurve] = []
        while arc_cut >= self.table.length_m - 1e-6:
            arc_cut -= self.table.length_m
            head.append(self.tail)
            if self.leg + 1 >= len(self.legs):
                self.tail = None
                self.head = tuple(head)
                flags.add("final_approach")
                return
            self.leg += 1
            self.tail = self.legs[self.leg].curve
            self.table = self.leg_tables[self.leg]
            self.static_ok = self.legs[self.leg].feasible
            self.rejoining = False
            self.via = None
            flags.add("leg_advanced")
        if arc_cut > 1e-3:
            s_cut = self.table.param_at(arc_cut)
            if 0.0 < s_cut < 1.0:
                piece, self.tail = self.tail.split(s_cut)
                head.append(piece)
                self.table = self.table.after_cut(s_cut, self.tail)
                if self.via is not None and join_index(self.tail) is None:
                    self.via = None  # the cut is past the waypoint: the next leg goes on
        if head:
            self.head = tuple(head)

    def through_reached(self) -> bool:
        """Has the waypoint the current curve still has to fly through (the leg's goal, or
        the spanned ``via``) counted as reached already, with a leg after it?"""
        through = self.leg + 1 if self.via is None else self.via
        return (
            self.tail is not None
            and not self.rejoining
            and through < self.next_waypoint < len(self.waypoints)
        )

    def can_span(self, max_length_m: float) -> bool:
        """Is the current curve a leg's last ``max_length_m`` or less, with a next leg to
        :meth:`span` into?"""
        return (
            self.via is None
            and not self.rejoining
            and self.tail is not None
            and self.leg + 1 < len(self.legs)
            and self.next_waypoint == self.leg + 1
            and self.table.length_m < max_length_m
        )

    def spanned(self, min_ctrl: int = 0) -> tuple[NurbsCurve, CurveTable]:
        """The current curve (with knots inserted up to ``min_ctrl`` control points, so that
        some are free before the join) and the next leg's as one (:func:`joined`), and its
        table."""
        tail = self.tail if self.tail.n_ctrl >= min_ctrl else refine(self.tail, min_ctrl)
        curve = joined(tail, self.legs[self.leg + 1].curve)
        return curve, CurveTable.of_curve(curve)

    def span(self, curve: NurbsCurve, table: CurveTable, flags: set[str]) -> None:
        """Plan on through the next waypoint: the current curve becomes :meth:`spanned`'s,
        to the goal of the leg after, passing through the waypoint (``via``) on its yaw.
        Near a waypoint the problem from the cut to it is short, and a conflict just past
        it is on the next leg, which no search of this one can change; the spanned curve
        puts both in one problem (the planner keeps the points at the join fixed, so the
        waypoint is still flown through on its yaw). Until the cut passes the join the
        waypoint counts only when it is reached within its acceptance radius ("spanned")."""
        self.via = self.leg + 1
        self.leg += 1
        self.tail, self.table = curve, table
        self.static_ok = self.static_ok and self.legs[self.leg].feasible
        flags.add("spanned")

    @property
    def via_pose(self) -> tuple[np.ndarray, float]:
        """The waypoint a spanned curve passes through: position (2,), yaw (rad)."""
        return self.waypoints[self.via].position_m, self.legs[self.via - 1].yaw_goal_rad

    def through_via(self, curve: NurbsCurve | None) -> NurbsCurve | None:
        """A curve from the cut to the :attr:`via_pose`, continued by the current leg's
        offline curve (None stays None)."""
        return None if curve is None else joined(curve, self.legs[self.leg].curve)

    def refine(self, min_ctrl: int, min_length_m: float) -> None:
        """Give a short current curve more control points (same geometry: the table holds)."""
        if self.tail.n_ctrl < min_ctrl and self.table.length_m > min_length_m:
            self.tail = refine(self.tail, min_ctrl)

    def accept(self, curve: NurbsCurve, table: CurveTable, static_ok: bool) -> None:
        """A new current curve from the cut point on."""
        self.tail = curve
        self.table = table
        self.static_ok = static_ok

    def path(self) -> tuple[NurbsCurve, ...]:
        """The path for guidance: committed pieces, the current curve, the next leg, and the
        straight run-out past the last waypoint once the next leg is the last. After a
        :meth:`rejoin`, until the cut reaches the current leg's goal, a straight on past that
        goal along its yaw takes the next leg's place (the run-out's at the last waypoint):
        an aircraft off its path is taken by guidance to the closest part of it, and the
        next leg's would take it past a waypoint it never reached."""
        pieces = list(self.head)
        if self.tail is not None:
            pieces.append(self.tail)
        if self.rejoining:
            last = self.leg + 1 >= len(self.legs) and self.runout is not None
            pieces.append(self.runout if last else self._past_goal)
            return tuple(pieces)
        if self.leg + 1 < len(self.legs):
            pieces.append(self.legs[self.leg + 1].curve)
        if self.leg + 2 >= len(self.legs) and self.runout is not None:
            pieces.append(self.runout)
        return tuple(pieces)
