"""Scenario format v1: the frozen dataclasses a scenario file becomes, and its error type.

Stateless value types (see :mod:`mission.scenario` for the format and conventions):
:class:`Scenario` and its parts; :meth:`TrafficSpec.state_at` gives an intruder's truth
position and velocity (NED) at a sim time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.conventions import DEFAULT_ACCEPTANCE_RADIUS_M
from mission.frames import GeoOrigin
from mission.zones import CircleZone, PolygonZone

__all__ = [
    "SCENARIO_VERSION",
    "DEFAULT_ACCEPTANCE_RADIUS_M",
    "MAX_INTRUDER_SPEED_M_S",
    "ScenarioError",
    "AircraftSpec",
    "ScenarioWaypoint",
    "TrackPoint",
    "TrafficSpec",
    "SensingSpec",
    "WindSpec",
    "LinkImpairment",
    "TimeWindow",
    "LinkFaults",
    "AdsbDropout",
    "GpsGlitch",
    "AutopilotReboot",
    "CompanionKill",
    "FaultsSpec",
    "Scenario",
]

SCENARIO_VERSION = 1
MAX_INTRUDER_SPEED_M_S = 400.0


class ScenarioError(ValueError):
    """A scenario that fails the schema. ``.path``: the file; ``.field``: the field path."""

    def __init__(self, path: str, field: str, reason: str) -> None:
        self.path = path
        self.field = field
        self.reason = reason
        where = f"{path}: {field}: " if field else f"{path}: "
        super().__init__(where + reason)


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class AircraftSpec:
    model: str
    airspeed_m_s: float
    min_turn_radius_m: float
    safe_radius_m: float


@dataclass(frozen=True)
class ScenarioWaypoint:
    north_m: float
    east_m: float
    yaw_deg: float | None = None
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M


@dataclass(frozen=True)
class TrackPoint:
    t_s: float
    north_m: float
    east_m: float
    alt_m: float


@dataclass(frozen=True)
class TrafficSpec:
    """One scripted intruder: constant velocity (``start_ned_m`` + ``velocity_ned_m_s``, the
    position at ``appear_s``) or a piecewise-linear ``track``. NED: down = -alt."""

    icao: int
    callsign: str
    appear_s: float = 0.0
    disappear_s: float | None = None
    start_ned_m: tuple[float, float, float] | None = None
    velocity_ned_m_s: tuple[float, float, float] | None = None
    track: tuple[TrackPoint, ...] = ()

    def __post_init__(self) -> None:
        cv = self.start_ned_m is not None and self.velocity_ned_m_s is not None
        if cv == bool(self.track):
            raise ValueError(
                "TrafficSpec needs exactly one motion: start_ned_m + velocity_ned_m_s, or track"
            )

    @property
    def kind(self) -> str:
        return "track" if self.track else "constant_velocity"

    def present(self, t_s: float) -> bool:
        if t_s < self.appear_s or (self.disappear_s is not None and t_s >= self.disappear_s):
            return False
        if self.track:
            return self.track[0].t_s <= t_s <= self.track[-1].t_s
        return True

    def state_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(pos_ned_m (3,), vel_ned_m_s (3,)) at sim time ``t_s``, or None when absent."""
        if not self.present(t_s):
            return None
        if not self.track:
            p0 = np.asarray(self.start_ned_m, dtype=float)
            v = np.asarray(self.velocity_ned_m_s, dtype=float)
            return p0 + v * (t_s - self.appear_s), v.copy()
        pts = self.track
        times = [p.t_s for p in pts]
        i = int(np.searchsorted(times, t_s, side="right")) - 1
        i = min(max(i, 0), len(pts) - 2)
        a, b = pts[i], pts[i + 1]
        pa = np.array([a.north_m, a.east_m, -a.alt_m])
        pb = np.array([b.north_m, b.east_m, -b.alt_m])
        v = (pb - pa) / (b.t_s - a.t_s)
        return pa + v * (t_s - a.t_s), v


@dataclass(frozen=True)
class SensingSpec:
    range_m: float = 1500.0
    adsb_rate_hz: float = 2.0
    position_noise_m: float = 0.0
    velocity_noise_m_s: float = 0.0
    latency_s: float = 0.0
    dropout_prob: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class WindSpec:
    north_m_s: float = 0.0
    east_m_s: float = 0.0


@dataclass(frozen=True)
class LinkImpairment:
    """One direction of the vehicle's MAVLink link, per datagram: dropped with probability
    ``loss``; delayed ``delay_s`` plus uniform jitter in [-``jitter_s``, +``jitter_s``] (sim
    seconds, never below 0, order kept); delivered twice with probability ``duplicate``; held
    back behind the next datagram with probability ``reorder``."""

    loss: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0

    @property
    def active(self) -> bool:
        return any((self.loss, self.delay_s, self.jitter_s, self.duplicate, self.reorder))


@dataclass(frozen=True)
class TimeWindow:
    """``start_s <= t < start_s + duration_s`` (sim seconds)."""

    start_s: float
    duration_s: float

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def contains(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


@dataclass(frozen=True)
class LinkFaults:
    """The whole-flight impairment of each direction and the blackout windows (nothing passes,
    either way)."""

    to_vehicle: LinkImpairment = LinkImpairment()
    from_vehicle: LinkImpairment = LinkImpairment()
    blackouts: tuple[TimeWindow, ...] = ()


@dataclass(frozen=True)
class AdsbDropout:
    """No ADSB_VEHICLE of intruder ``icao`` (None: of every intruder) within ``window``."""

    window: TimeWindow
    icao: int | None = None

    def hides(self, icao: int, t_s: float) -> bool:
        return (self.icao is None or self.icao == icao) and self.window.contains(t_s)


@dataclass(frozen=True)
class GpsGlitch:
    """The vehicle's position estimate is off by (``north_m``, ``east_m``) within ``window``,
    then recovers at once."""

    window: TimeWindow
    north_m: float
    east_m: float


@dataclass(frozen=True)
class AutopilotReboot:
    at_s: float


@dataclass(frozen=True)
class CompanionKill:
    """SIGKILL the companion at sim time ``at_s``; start it again ``restart_after_s`` later
    (None: never)."""

    at_s: float
    restart_after_s: float | None = None


@dataclass(frozen=True)
class FaultsSpec:
    """The scenario's ``faults:`` section. ``seed`` drives every random draw (loss, jitter,
    duplication, reordering); the same seed and flight give the same fault pattern."""

    seed: int = 0
    link: LinkFaults = LinkFaults()
    adsb_dropouts: tuple[AdsbDropout, ...] = ()
    gps_glitch: GpsGlitch | None = None
    autopilot_reboot: AutopilotReboot | None = None
    companion_kill: CompanionKill | None = None

    @property
    def any_vehicle_fault(self) -> bool:
        """Something the SITL applies (all but the companion kill)."""
        link = self.link
        return bool(
            link.to_vehicle.active
            or link.from_vehicle.active
            or link.blackouts
            or self.adsb_dropouts
            or self.gps_glitch
            or self.autopilot_reboot
        )


@dataclass(frozen=True)
class Scenario:
    version: int
    name: str
    origin: GeoOrigin
    aircraft: AircraftSpec
    altitude_m: float
    mission: tuple[ScenarioWaypoint, ...]
    no_fly_zones: tuple[CircleZone | PolygonZone, ...]
    traffic: tuple[TrafficSpec, ...]
    sensing: SensingSpec
    wind: WindSpec
    duration_s: float
    separation_band_m: float = 30.0
    description: str = ""
    path: str | None = None
    faults: FaultsSpec | None = None

    def waypoints_ne(self) -> np.ndarray:
        """(n, 2) mission waypoints (north_m, east_m)."""
        return np.array([[w.north_m, w.east_m] for w in self.mission], dtype=float)
