"""Mission progress and the cut point: which leg, which waypoint next, where to cut the curve.

Inputs: the mission's waypoints and offline legs (one curve per leg), then per replan the
aircraft's (north_m, east_m) position and how far ahead the plan takes effect (airspeed x
t_s). Output: the current curve (from the last cut point to the leg's goal, or None on the
final approach), the committed pieces behind it, the whole path for guidance and the flags of
what happened ("waypoint_reached", "mission_complete", "leg_advanced", "final_approach",
"leg_resync").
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

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from companion.planning.initial_path import LegPlan, refine
from companion.planning.nurbs import NurbsCurve
from companion.state import Waypoint

__all__ = ["CurveTable", "MissionProgress"]

PROJECTION_WINDOW_M = 250.0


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
        """From samples already evaluated (e.g. the optimisation problem's)."""
        ab = points_m[1:] - points_m[:-1]
        ab2 = (ab * ab).sum(1)
        arc = np.concatenate([[0.0], np.cumsum(np.sqrt(ab2))])
        table = CurveTable(s, points_m, arc, tangents)
        object.__setattr__(table, "_seg_cache", (ab, ab2))  # for project(), computed anyway
        return table

    @property
    def length_m(self) -> float:
        return float(self.arc_m[-1])

    def param_at(self, arc_m: float) -> float:
        """The curve parameter at an arc length (linear between samples)."""
        return float(np.interp(arc_m, self.arc_m, self.s))

    def _segments(self) -> tuple[np.ndarray, np.ndarray]:
        """(segment vectors (m - 1, 2), their squared lengths), cached."""
        seg = self.__dict__.get("_seg_cache")
        if seg is None:
            ab = self.points_m[1:] - self.points_m[:-1]
            seg = (ab, (ab * ab).sum(1))
            object.__setattr__(self, "_seg_cache", seg)
        return seg

    def after_cut(self, s_cut: float, tail: NurbsCurve) -> CurveTable:
        """The table of ``tail`` (the curve split at ``s_cut``) from this one, without
        re-evaluating: same geometry, s' = (s - s_cut) / (1 - s_cut)."""
        keep = (self.s > s_cut + 1e-12).nonzero()[0]  # take() rows: cheaper than a mask
        s_new = np.concatenate([[0.0], (self.s.take(keep) - s_cut) / (1.0 - s_cut)])
        cp = tail.control_points[:, :2]
        return CurveTable.from_samples(
            s_new,
            np.concatenate([cp[:1], self.points_m.take(keep, axis=0)]),
            np.concatenate([cp[1:2] - cp[:1], self.tangents.take(keep, axis=0)]),
        )

    def project(self, pos: np.ndarray, window_m: float = PROJECTION_WINDOW_M) -> float:
        """Arc length (m) of the point closest to ``pos``, searched only over the first
        ``window_m``: the aircraft is near the last cut point, and a global search would jump
        ahead wherever the path comes back near itself (a loop). Negative (the along-track
        distance) when the aircraft is behind the curve's start, so that a cut computed from
        it waits for the aircraft instead of running ahead of it at airspeed."""
        n = min(max(2, int(self.arc_m.searchsorted(window_m)) + 1), len(self.arc_m))
        ab, ab2 = self._segments()
        a, ab, arc = self.points_m[: n - 1], ab[: n - 1], self.arc_m[:n]
        f = np.clip(((pos - a) * ab).sum(1) / np.maximum(ab2[: n - 1], 1e-12), 0.0, 1.0)
        d2 = ((a + f[:, None] * ab - pos) ** 2).sum(1)
        k = int(d2.argmin())
        if k == 0 and f[0] <= 0.0:
            return float(min(0.0, ((pos - a[0]) * ab[0]).sum() / max(np.linalg.norm(ab[0]), 1e-9)))
        return float(arc[k] + f[k] * (arc[k + 1] - arc[k]))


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

    @property
    def goal_pose(self) -> tuple[np.ndarray, float]:
        """The current leg's goal: position (2,) and yaw (rad)."""
        return self.waypoints[self.leg + 1].position_m, self.legs[self.leg].yaw_goal_rad

    def update_reached(self, pos: np.ndarray, flags: set[str]) -> None:
        """Count waypoints reached: within the acceptance radius, or passed (beyond the
        waypoint along its leg's goal yaw) once the cut point is on a later leg."""
        while self.next_waypoint < len(self.waypoints):
            wp = self.waypoints[self.next_waypoint]
            leg = self.legs[self.next_waypoint - 1]
            d = pos - wp.position_m
            along = float(np.dot(d, [np.cos(leg.yaw_goal_rad), np.sin(leg.yaw_goal_rad)]))
            near = np.hypot(d[0], d[1]) <= wp.acceptance_radius_m
            passed = self.leg >= self.next_waypoint and along >= 0.0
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
            flags.add("leg_advanced")
        if arc_cut > 1e-3:
            s_cut = self.table.param_at(arc_cut)
            if 0.0 < s_cut < 1.0:
                piece, self.tail = self.tail.split(s_cut)
                head.append(piece)
                self.table = self.table.after_cut(s_cut, self.tail)
        if head:
            self.head = tuple(head)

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
        straight run-out past the last waypoint once the next leg is the last."""
        pieces = list(self.head)
        if self.tail is not None:
            pieces.append(self.tail)
        if self.leg + 1 < len(self.legs):
            pieces.append(self.legs[self.leg + 1].curve)
        if self.leg + 2 >= len(self.legs) and self.runout is not None:
            pieces.append(self.runout)
        return tuple(pieces)
