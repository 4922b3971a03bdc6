"""The runner's view of the replanner: the :class:`PlanSource` protocol and :class:`PlanOutcome`.

(Three names, three things: :mod:`companion.fly.flight_plan` is *what* is flown — waypoints and
zones; this module is the *replanner as the runner sees it*; :mod:`companion.planning.planner`
is the optimiser behind it.)

Inputs: the ownship (:class:`companion.decode.VehicleState`), the tracks
(:class:`companion.tracker.Track` tuple, predicted to ``now_s``) and vehicle time ``now_s``.
Output: a :class:`PlanOutcome` — the path to follow as a
:class:`companion.guidance.vector_field.PathTable` (None: keep the previous path), whether the
replan was feasible, its cost, the leg being flown, whether the mission is complete, and a
JSON-able ``info`` dict for the planner log. Rate: once per replan (every t_s of vehicle time),
called from the planner worker thread, so implementations must not touch the link.

:class:`PlannerAdapter` wraps ``companion.planning.planner.Planner`` (``step(state, tracks,
now) -> PlanResult``) into a PlanSource; :func:`build_plan_source` constructs it for a
:class:`companion.fly.flight_plan.FlightPlan` and :class:`AircraftSettings`, with the
:class:`PlannerOptions` the command line chose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from companion.guidance.vector_field import PathTable

__all__ = [
    "AircraftSettings",
    "PlanOutcome",
    "PlanSource",
    "PlannerAdapter",
    "PlannerOptions",
    "build_plan_source",
]


@dataclass(frozen=True)
class AircraftSettings:
    """What the planner assumes of the aircraft and its sensing (defaults: ``swerve fly``'s
    without ``--scenario``)."""

    #: planning airspeed, m/s
    airspeed_m_s: float = 23.0
    #: the aircraft's minimum turn radius (κmax = 1 / it), m
    min_turn_radius_m: float = 100.0
    #: R_safe: the separation the planner keeps from every intruder, m
    safe_radius_m: float = 50.0
    #: R_view: traffic farther than this (horizontally) is not planned around, m
    view_range_m: float = 1500.0
    #: traffic more than this above or below is not planned around, m
    vertical_band_m: float = 30.0


@dataclass(frozen=True)
class PlannerOptions:
    """How the replanner runs: the Velocity-Obstacle constraint on/off, the seed, the
    optimiser's hard wall-clock stop per replan (``deadline_s``, None: none; the default 50 ms
    is half the 0.1 s replan period — the evaluation budget normally ends a replan first, which
    keeps decisions independent of the machine's speed and of a SITL speedup; the deadline
    only guards against a stall) and the budget of the offline initial paths through no-fly
    zones (``offline_evals``, None: the planner's default)."""

    use_vo: bool = True
    seed: int = 0
    deadline_s: float | None = 0.05
    offline_evals: int | None = None


@dataclass(frozen=True)
class PlanOutcome:
    table: PathTable | None
    feasible: bool
    cost: float | None = None
    leg: int | None = None
    legs: int | None = None
    complete: bool = False
    intruders: int = 0
    info: dict[str, Any] = field(default_factory=dict)


class PlanSource(Protocol):
    def replan(self, state, tracks, now_s: float) -> PlanOutcome: ...


class PlannerAdapter:
    """A :class:`PlanSource` over ``companion.planning.planner.Planner``.

    The planner is built on the first :meth:`replan` (in the worker thread: the offline initial
    paths through no-fly zones may take a while) with the aircraft's position and course at
    that moment as the start waypoint, followed by the flight plan's waypoints. The planner
    owns the fallback: on an infeasible step its ``path`` is still the last accepted one, which
    is what the outcome carries. The PathTable is rebuilt only when the path changed.
    """

    def __init__(
        self,
        plan,
        settings: AircraftSettings,
        options: PlannerOptions = PlannerOptions(),
        config=None,
    ):
        self.plan, self.settings, self.options, self._config = plan, settings, options, config
        self._reset_requested = False
        self._first_leg = 0  # the plan's waypoints before this one were reached before a reset
        self._last_leg = 0
        self._forget()

    def _forget(self) -> None:
        self.planner = None
        self._table = None

    def _build(self, state) -> None:
        speed = float(np.hypot(state.vn_m_s, state.ve_m_s))
        course = state.course_rad if speed > 3.0 else state.yaw_rad
        self.prebuild(state.north_m, state.east_m, float(course))

    def prebuild(self, north_m: float, east_m: float, course_rad: float) -> None:
        """Build the planner now, starting at (north_m, east_m) on ``course_rad``: the offline
        initial paths are computed here, before the flight (``swerve fly --preplan``)."""
        from companion.planning.initial_path import Waypoint
        from companion.planning.planner import Planner, PlannerConfig
        from companion.planning.problem import PlanningLimits

        s, o = self.settings, self.options
        limits = PlanningLimits(
            airspeed_m_s=s.airspeed_m_s,
            min_turn_radius_m=s.min_turn_radius_m,
            safe_radius_m=s.safe_radius_m,
            view_range_m=s.view_range_m,
            use_vo=o.use_vo,
        )
        extra = {} if o.offline_evals is None else {"offline_evals": o.offline_evals}
        config = self._config or PlannerConfig(limits=limits, deadline_s=o.deadline_s, **extra)
        start = Waypoint(float(north_m), float(east_m), float(course_rad), 0.0)
        remaining = self.plan.waypoints[self._first_leg :]
        self.planner = Planner([start, *remaining], self.plan.zones, config, seed=o.seed)

    def reset(self) -> None:
        """Forget the planner (vehicle reboot): the next replan builds a new one from the
        aircraft's position then, to the waypoints not yet reached (the mission resumes at the
        leg it was on). Safe to call while a replan runs in the worker thread (the flag is
        acted on at the start of the next replan, in that thread)."""
        self._reset_requested = True

    def replan(self, state, tracks, now_s: float) -> PlanOutcome:
        if self._reset_requested:
            self._reset_requested = False
            self._first_leg = self._last_leg
            self._forget()
        built = self.planner is None
        if built:
            self._build(state)
        r = self.planner.step(state, tracks, now_s)
        if self._table is None or r.changed or built:
            self._table = PathTable.from_curves(r.path) if r.path else self._table
        legs = len(self.plan.waypoints)
        target = min(max(self._first_leg + r.next_waypoint - 1, 0), legs - 1)
        self._last_leg = target
        info = {
            "accepted": r.accepted,
            "optimised": r.optimised,
            "changed": r.changed,
            "violation": r.violation,
            "nfev": r.nfev,
            "planner_ms": round(r.elapsed_s * 1e3, 3),
            "flags": sorted(r.flags),
        }
        return PlanOutcome(
            table=self._table,
            feasible=bool(r.feasible),
            cost=float(r.cost),
            leg=target,
            legs=legs,
            complete=bool(r.mission_complete),
            intruders=int(r.intruders_in_view),
            info=info,
        )


def build_plan_source(
    plan, settings: AircraftSettings, options: PlannerOptions = PlannerOptions()
) -> PlanSource:
    """The production PlanSource for a flight plan, aircraft settings and planner options."""
    return PlannerAdapter(plan, settings, options)
