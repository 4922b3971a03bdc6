"""Fixed encounter geometries for the kinematic closed loop (tests and ``swerve bench planner``).

Inputs: a name from :data:`NAMES`. Output: an :class:`Encounter` (waypoints, no-fly zones,
in-code constant-velocity intruders, duration). Pure and fixed: the crowded geometries come
from a seeded generator, so they are the same every time. The names start with
``synthetic-``: these are not the built-in YAML scenarios (``mission/scenarios``), whose
geometry differs (``run_scenario`` flies those). Aircraft: the test aircraft of
``PlanningLimits()`` (23 m/s, 100 m minimum turn radius, R_safe 50 m, R_view 1500 m).

Conflicts are designed, not random: each intruder is placed so that, if nobody manoeuvred, it
would be at a chosen point of the nominal (straight) path at the moment the aircraft is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from companion.planning.initial_path import Waypoint
from companion.sim.traffic import Intruder

__all__ = ["Encounter", "NAMES", "encounter", "collision_intruder"]

V = 23.0


@dataclass(frozen=True)
class Encounter:
    name: str
    waypoints: tuple[Waypoint, ...]
    zones: tuple[tuple, ...]
    intruders: tuple[Intruder, ...]
    duration_s: float


def collision_intruder(
    icao: int, meet_ne_m, meet_t_s: float, course_rad: float, speed_m_s: float
) -> Intruder:
    """An intruder that is at ``meet_ne_m`` at ``meet_t_s`` flying ``course_rad``."""
    v = speed_m_s * np.array([np.cos(course_rad), np.sin(course_rad)])
    start = np.asarray(meet_ne_m, dtype=float) - v * meet_t_s
    return Intruder(icao, float(start[0]), float(start[1]), float(v[0]), float(v[1]))


def _north_leg(length_m: float = 1800.0) -> tuple[Waypoint, ...]:
    return (Waypoint(0.0, 0.0, 0.0), Waypoint(length_m, 0.0, 0.0))


def _crowded(n: int, seed: int) -> tuple[Intruder, ...]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        t = float(rng.uniform(15.0, 80.0))
        # meeting points along the nominal straight legs (north leg, then the turn leg)
        along = V * t
        c = np.sqrt(0.5)
        meet = (
            (along, 0.0)
            if along <= 1500.0
            else (1500.0 + c * (along - 1500.0), c * (along - 1500.0))
        )
        course = float(rng.uniform(-np.pi, np.pi))
        speed = float(rng.uniform(15.0, 35.0))
        out.append(collision_intruder(0xC00000 + i, meet, t, course, speed))
    return tuple(out)


def encounter(name: str) -> Encounter:
    """One of :data:`NAMES` (ValueError otherwise)."""
    if name == "synthetic-head-on":
        return Encounter(
            name,
            _north_leg(),
            (),
            (collision_intruder(1, (1000, 0), 1000 / V, np.pi, 25.0),),
            110.0,
        )
    if name == "synthetic-crossing":
        return Encounter(
            name,
            _north_leg(),
            (),
            (collision_intruder(2, (1000, 0), 1000 / V, -np.pi / 2, 25.0),),
            110.0,
        )
    if name == "synthetic-overtaking":  # we overtake a slower aircraft flying our leg
        return Encounter(
            name, _north_leg(), (), (collision_intruder(3, (1100, 0), 1100 / V, 0.0, 12.0),), 110.0
        )
    if name == "synthetic-overtaken":  # a faster aircraft comes up from behind
        return Encounter(
            name, _north_leg(), (), (collision_intruder(4, (1100, 0), 1100 / V, 0.0, 40.0),), 110.0
        )
    if name == "synthetic-zones":
        zones = (
            ("circle", 600.0, 40.0, 150.0),
            ("polygon", [(1100, -200), (1300, -200), (1300, 100), (1100, 100)]),
        )
        return Encounter(
            name,
            _north_leg(),
            zones,
            (collision_intruder(5, (1500, 0), 1500 / V, np.pi, 25.0),),
            120.0,
        )
    if name == "synthetic-crowded-12":
        wps = (
            Waypoint(0.0, 0.0, 0.0),
            Waypoint(1500.0, 0.0, 0.0),
            Waypoint(2300.0, 800.0, np.pi / 2),
        )
        zones = (("circle", 800.0, 450.0, 150.0), ("circle", 2000.0, -300.0, 200.0))
        return Encounter(name, wps, zones, _crowded(12, 11), 180.0)
    if name == "synthetic-crowded-20":  # the timing case: 20 intruders, 5 zones
        wps = (
            Waypoint(0.0, 0.0, 0.0),
            Waypoint(1500.0, 0.0, 0.0),
            Waypoint(2300.0, 800.0, np.pi / 2),
        )
        zones = (
            ("circle", 800.0, 450.0, 150.0),
            ("circle", 2000.0, -300.0, 200.0),
            ("circle", 300.0, -500.0, 120.0),
            ("polygon", [(1100, -700), (1400, -700), (1400, -450), (1100, -450)]),
            ("polygon", [(2600, 300), (2900, 300), (2900, 500), (2600, 500)]),
        )
        return Encounter(name, wps, zones, _crowded(20, 23), 300.0)
    raise ValueError(f"encounter: unknown name {name!r}; known: {', '.join(NAMES)}")


NAMES = (
    "synthetic-head-on",
    "synthetic-crossing",
    "synthetic-overtaking",
    "synthetic-overtaken",
    "synthetic-zones",
    "synthetic-crowded-12",
    "synthetic-crowded-20",
)
