"""Constant-speed Dubins aircraft with a bounded turn rate (planar, NED north/east).

State: :class:`DubinsState` (north_m, east_m, course_rad, t_s); airspeed and the turn limit
are parameters. Input per step: a turn-rate command (rad/s, clockwise positive, i.e. course
increasing), saturated at ``airspeed * kappa_max``. Output: the next state, integrated exactly
(a circular arc for constant turn rate over the step). Pure; no wind (ground = air velocity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from companion.guidance import kernels as _k

__all__ = ["DubinsState", "DubinsParams", "dubins_step"]


@dataclass(frozen=True)
class DubinsState:
    north_m: float
    east_m: float
    course_rad: float
    t_s: float = 0.0

    @property
    def position_m(self) -> np.ndarray:
        return np.array([self.north_m, self.east_m])


@dataclass(frozen=True)
class DubinsParams:
    airspeed_m_s: float = 23.0
    kappa_max_per_m: float = 1.0 / 100.0

    @property
    def max_turn_rate_rad_s(self) -> float:
        return self.airspeed_m_s * self.kappa_max_per_m


def dubins_step(
    state: DubinsState, turn_rate_rad_s: float, dt_s: float, params: DubinsParams
) -> DubinsState:
    """Advance ``dt_s`` with the (saturated) turn rate held constant; exact arc integration.

    A non-finite command is treated as 0 (fly straight) rather than poisoning the state.
    Computed by :func:`companion.guidance.kernels.dubins` (the kinematic loop's compiled
    steps use the same function).
    """
    north, east, psi = _k.dubins(
        float(state.north_m),
        float(state.east_m),
        float(state.course_rad),
        float(turn_rate_rad_s),
        float(dt_s),
        float(params.airspeed_m_s),
        float(params.max_turn_rate_rad_s),
    )
    return DubinsState(north, east, psi, state.t_s + dt_s)
