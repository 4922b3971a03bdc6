"""The ownship and intruder values every stage past the decode edge shares.

:class:`Waypoint` is one mission target in the local frame (the flight plan's and the
planner's). :class:`VehicleState` is the ownship (built by :mod:`companion.decode` from
GLOBAL_POSITION_INT + ATTITUDE + VFR_HUD, or by a simulation); :class:`Track` is one intruder
(built by :mod:`companion.tracker` from ADS-B reports, or by a simulation). The tracker, the
planner, guidance, the setpoint stage and the kinematic closed loop all take these two types,
so no stage copies fields between look-alike classes. Pure: no MAVLink, no clock.

Units and frames: SI and radians; positions NED (north, east, down, metres) about the local
origin; velocities NED m/s over ground; angles clockwise from north; times in seconds of
vehicle time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission.conventions import DEFAULT_ACCEPTANCE_RADIUS_M
from mission.frames import GeoOrigin

__all__ = ["Track", "VehicleState", "Waypoint"]


@dataclass(frozen=True)
class VehicleState:
    """Ownship at vehicle time ``time_s``, NED about ``origin``.

    Required: position and ground velocity. The rest is what the autopilot reports when it
    reports it: attitude from the latest ATTITUDE and airspeed from the latest VFR_HUD (NaN
    until one arrives), the geodetic fix, the origin and where it came from (``"home"`` or
    ``"scenario"``; empty for a simulated state).
    """

    time_s: float
    north_m: float
    east_m: float
    down_m: float
    vn_m_s: float
    ve_m_s: float
    vd_m_s: float = 0.0
    roll_rad: float = math.nan
    pitch_rad: float = math.nan
    yaw_rad: float = math.nan
    airspeed_m_s: float = math.nan
    lat_deg: float = math.nan
    lon_deg: float = math.nan
    alt_amsl_m: float = math.nan
    relative_alt_m: float = math.nan
    origin: GeoOrigin | None = None
    origin_source: str = ""

    @property
    def groundspeed_m_s(self) -> float:
        return math.hypot(self.vn_m_s, self.ve_m_s)

    @property
    def course_rad(self) -> float:
        """Course over ground, clockwise from north (radians)."""
        return math.atan2(self.ve_m_s, self.vn_m_s)

    @property
    def altitude_m(self) -> float:
        """Altitude above the origin (up)."""
        return -self.down_m


@dataclass(frozen=True)
class Track:
    """One intruder: position (3,) m NED and velocity (3,) m/s NED, valid at ``t_s``.

    ``altitude_valid`` False means the report carried no altitude and ``position_ned_m[2]``
    was set to the ownship's down at that time; ``velocity_valid`` False means the velocity was
    estimated (or zero) rather than reported.
    """

    icao: int
    callsign: str
    t_s: float
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    altitude_valid: bool = True
    velocity_valid: bool = True

    @classmethod
    def level(
        cls, icao: int, t_s: float, north_m: float, east_m: float, vn_m_s: float, ve_m_s: float
    ) -> Track:
        """A level intruder at down 0 (for simulations and tests that work in the plane)."""
        return cls(
            int(icao),
            "",
            float(t_s),
            np.array([north_m, east_m, 0.0], dtype=float),
            np.array([vn_m_s, ve_m_s, 0.0], dtype=float),
        )

    def predict(self, t_s: float) -> Track:
        """The track moved at constant velocity to time ``t_s``."""
        dt = float(t_s) - self.t_s
        return Track(
            self.icao,
            self.callsign,
            float(t_s),
            self.position_ned_m + dt * self.velocity_ned_m_s,
            self.velocity_ned_m_s,
            self.altitude_valid,
            self.velocity_valid,
        )


@dataclass(frozen=True)
class Waypoint:
    """A mission target: NED position about the origin, altitude above it (up, m), an optional
    yaw to pass it with (None: free) and the acceptance radius (m)."""

    north_m: float
    east_m: float
    yaw_rad: float | None = None
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M
    alt_m: float = 0.0

    @property
    def position_m(self) -> np.ndarray:
        """(2,) north/east, m."""
        return np.array([self.north_m, self.east_m], dtype=float)
