"""The kinematic closed loop's outcome: its trajectory as a truth log, scored by mission.scoring.

Inputs: the trajectory a loop flew, one row per simulation step (:class:`Trajectory`: ownship
NED position and ground velocity, course, airspeed; each intruder's NED truth, NaN where it
is absent), and a truth-log header (:func:`truth_header` for in-code missions, or
``mission.truth.header_from_scenario`` for a scenario, as the SITL writes it). Output:
:func:`truth_log` gives the :class:`mission.truth.TruthLog` that ``read_truth_log`` would
return for the same samples written by ``TruthLogWriter`` (built in memory, no file), so
``mission.scoring.score`` judges a kinematic run exactly as it judges a SITL flight: loss of
separation, no-fly-zone incursion and waypoint reached have one definition.
:func:`waypoint_passes` adds what the truth log does not score: the miss distance and yaw
error of each waypoint pass. Pure functions of their inputs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from mission.truth import TRUTH_VERSION, IntruderTrack, TruthLog
from mission.zones import CircleZone, ZoneSet

__all__ = [
    "IntruderTruth",
    "Trajectory",
    "max_deviation_m",
    "truth_header",
    "truth_log",
    "waypoint_passes",
]


@dataclass(frozen=True)
class IntruderTruth:
    """One intruder's truth at every step: ``ned_m`` and ``vel_ned_m_s`` (T, 3), NaN rows
    where it is absent."""

    callsign: str
    ned_m: np.ndarray
    vel_ned_m_s: np.ndarray


@dataclass(frozen=True)
class Trajectory:
    """What a loop flew, one row per step: ``t_s`` (T,), ``own_ned_m`` (T, 3),
    ``own_vel_ned_m_s`` (T, 3), ``course_rad`` (T,), ``airspeed_m_s`` (T,), ``intruders``
    icao -> :class:`IntruderTruth`."""

    t_s: np.ndarray
    own_ned_m: np.ndarray
    own_vel_ned_m_s: np.ndarray
    course_rad: np.ndarray
    airspeed_m_s: np.ndarray
    intruders: Mapping[int, IntruderTruth] = field(default_factory=dict)


def _zone_header(zone: object) -> dict:
    if isinstance(zone, CircleZone):
        return {
            "circle": {"north_m": zone.north_m, "east_m": zone.east_m, "radius_m": zone.radius_m}
        }
    return {"polygon": [[float(n), float(e)] for n, e in zone.vertices_ne_m]}


def truth_header(
    waypoints: Sequence[object],
    zones: Sequence[object] | ZoneSet,
    *,
    safe_radius_m: float,
    min_turn_radius_m: float,
    rate_hz: float,
    scenario: str = "",
    altitude_m: float = 0.0,
    separation_band_m: float = 30.0,
) -> dict:
    """The truth-log header (the keys of ``mission.truth.header_from_scenario``) for a mission
    given in code: ``waypoints`` with ``north_m, east_m, yaw_rad, acceptance_radius_m``, zones
    as ``ZoneSet.from_specs`` takes them. ``origin`` is None: such a mission is local only."""
    zs = zones if isinstance(zones, ZoneSet) else ZoneSet.from_specs(zones)
    return {
        "type": "header",
        "version": TRUTH_VERSION,
        "scenario": scenario,
        "origin": None,
        "safe_radius_m": float(safe_radius_m),
        "min_turn_radius_m": float(min_turn_radius_m),
        "separation_band_m": float(separation_band_m),
        "altitude_m": float(altitude_m),
        "waypoints": [
            {
                "north_m": float(w.north_m),
                "east_m": float(w.east_m),
                "yaw_deg": None if w.yaw_rad is None else math.degrees(w.yaw_rad),
                "acceptance_radius_m": float(w.acceptance_radius_m),
            }
            for w in waypoints
        ],
        "first_scored_waypoint": 1,
        "no_fly_zones": [_zone_header(z) for z in zs.zones],
        "rate_hz": float(rate_hz),
    }


def truth_log(header: Mapping[str, object], traj: Trajectory) -> TruthLog:
    """The in-memory truth log of ``traj`` under ``header`` (see the module docstring).

    Every step is a sample: mode GUIDED (the companion flies the whole loop), armed, mission
    sequence 0; attitude is (NaN, 0, course): the kinematic aircraft flies level and has no
    bank angle. An intruder is listed in the samples where its row is finite.
    """
    n = len(traj.t_s)
    att = np.column_stack([np.full(n, np.nan), np.zeros(n), traj.course_rad]).reshape(n, 3)
    tracks = {}
    for icao, it in traj.intruders.items():
        idx = np.flatnonzero(np.all(np.isfinite(it.ned_m), axis=1))
        if idx.size:
            tracks[int(icao)] = IntruderTrack(
                icao=int(icao),
                callsign=str(it.callsign),
                t_s=np.asarray(traj.t_s, dtype=float)[idx],
                ned_m=np.asarray(it.ned_m, dtype=float)[idx],
                vel_ned_m_s=np.asarray(it.vel_ned_m_s, dtype=float)[idx],
                sample_index=idx,
            )
    return TruthLog(
        header={**header, "type": "header", "version": TRUTH_VERSION},
        t_s=np.asarray(traj.t_s, dtype=float),
        own_ned=np.asarray(traj.own_ned_m, dtype=float).reshape(n, 3),
        own_vel=np.asarray(traj.own_vel_ned_m_s, dtype=float).reshape(n, 3),
        own_att=att,
        airspeed_m_s=np.asarray(traj.airspeed_m_s, dtype=float).reshape(n),
        modes=("GUIDED",) * n,
        armed=np.ones(n, dtype=bool),
        mission_seq=np.zeros(n, dtype=int),
        intruders=dict(sorted(tracks.items())),
    )


def waypoint_passes(
    t_s: np.ndarray,
    own_ne: np.ndarray,
    course_rad: np.ndarray,
    waypoints: Sequence[object],
    reached_s: Sequence[float],
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(miss_m, yaw_error_deg) per waypoint after the first, in order.

    ``reached_s``: the times scoring counted waypoints 1, 2, ... reached (``waypoint_reached_s``
    of the summary). A reached waypoint's pass is the run of samples inside its acceptance
    radius from the reach time on (at least the sample at the reach time); a waypoint never
    reached is judged at its closest sample after the previous pass. The figures are taken at
    the closest sample of the pass: its distance, and the course error to the waypoint's yaw
    (0 when the waypoint has no yaw). NaN when no sample is left.
    """
    t = np.asarray(t_s, dtype=float)
    miss, yaw_err = [], []
    start = 0
    for i, wp in enumerate(waypoints[1:]):
        d = np.hypot(own_ne[start:, 0] - wp.north_m, own_ne[start:, 1] - wp.east_m)
        if d.size == 0:
            miss.append(math.nan)
            yaw_err.append(math.nan)
            continue
        if i < len(reached_s):
            k0 = min(int(np.searchsorted(t[start:], reached_s[i])), d.size - 1)
            end = k0
            while end + 1 < d.size and d[end + 1] <= wp.acceptance_radius_m:
                end += 1
            k = k0 + int(np.argmin(d[k0 : end + 1]))
        else:
            k = int(np.argmin(d))
        miss.append(float(d[k]))
        if wp.yaw_rad is None:
            yaw_err.append(0.0)
        else:
            e = (course_rad[start + k] - wp.yaw_rad + np.pi) % (2 * np.pi) - np.pi
            yaw_err.append(float(np.degrees(abs(e))))
        start += k
    return tuple(miss), tuple(yaw_err)


def max_deviation_m(
    own_ne: np.ndarray,
    waypoints: Sequence[object],
    turn_radius_m: float,
    reached_s: Sequence[float] = (),
    t_s: np.ndarray | None = None,
) -> float:
    """Largest horizontal distance (m) of the flown track from the nominal path.

    The nominal path is the mission's fly-by path (``mission.nominal.fillet_path``: straight
    legs joined by arcs of the turn radius, sampled every metre, so the figure is good to
    0.5 m); the track is ``own_ne`` (T, 2) up to the time the last waypoint was reached
    (``reached_s`` complete and ``t_s`` given), all of it otherwise: what is flown past the
    mission's end is not a deviation from it. This is the nuisance metric's "deviated from
    the nominal path"."""
    from scipy.spatial import cKDTree

    from mission.nominal import fillet_path

    own = np.asarray(own_ne, dtype=float).reshape(-1, 2)
    if t_s is not None and len(reached_s) == len(waypoints) - 1 and len(reached_s):
        own = own[np.asarray(t_s) <= reached_s[-1]]
    if own.size == 0:
        return 0.0
    wps = np.array([[w.north_m, w.east_m] for w in waypoints], dtype=float)
    if len(wps) < 2:
        return float(np.max(np.hypot(*(own - wps[0]).T)))
    nominal = fillet_path(wps, turn_radius_m, step_m=1.0)
    nominal = np.vstack([wps[:1], nominal])
    return float(cKDTree(nominal).query(own)[0].max())
