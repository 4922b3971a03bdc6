"""Traffic for the kinematic closed loop: constant-velocity intruders.

Input: intruder definitions, either in code (:class:`Intruder`, flying level at down 0) or
scenario ``TrafficSpec`` objects (anything with ``icao``, optionally ``callsign``, and
``state_at(t_s) -> (pos_ned (3,), vel_ned (3,)) | None``). Output: ``truth_at(t_s) ->
list[(icao, callsign, pos_ned (3,), vel_ned (3,))]`` and its horizontal part ``states_at(t_s)
-> list[(icao, pos_ne (2,), vel_ne (2,))]`` for the intruders present at that time, in the
order given. Pure (intruders are immutable and their motion is a function of time).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Intruder", "TrafficModel"]


@dataclass(frozen=True)
class Intruder:
    """Constant-velocity intruder: position (m) at t = 0 s, velocity (m/s), presence window."""

    icao: int
    north_m: float
    east_m: float
    vn_m_s: float
    ve_m_s: float
    appear_s: float = 0.0
    disappear_s: float | None = None

    def state_at(self, t_s: float):
        if t_s < self.appear_s or (self.disappear_s is not None and t_s > self.disappear_s):
            return None
        pos = np.array([self.north_m + self.vn_m_s * t_s, self.east_m + self.ve_m_s * t_s, 0.0])
        return pos, np.array([self.vn_m_s, self.ve_m_s, 0.0])


@dataclass(frozen=True)
class TrafficModel:
    intruders: Sequence[object] = ()

    @staticmethod
    def of(intruders: Iterable[object]) -> TrafficModel:
        return TrafficModel(tuple(intruders))

    def truth_at(self, t_s: float) -> list[tuple[int, str, np.ndarray, np.ndarray]]:
        """(icao, callsign, pos_ned (3,), vel_ned (3,)) of each intruder present at ``t_s``."""
        out = []
        for k, intr in enumerate(self.intruders):
            st = intr.state_at(t_s)
            if st is None:
                continue
            pos, vel = st
            out.append(
                (
                    int(getattr(intr, "icao", k)),
                    str(getattr(intr, "callsign", "")),
                    np.asarray(pos, float)[:3],
                    np.asarray(vel, float)[:3],
                )
            )
        return out

    def truth_grid(self, t_s: np.ndarray) -> list[tuple[int, str, np.ndarray, np.ndarray]]:
        """(icao, callsign, pos_ned (T, 3), vel_ned (T, 3)) per intruder over the times ``t_s``,
        NaN rows where it is absent: the same numbers as :meth:`truth_at` at each time
        (constant-velocity intruders are computed as arrays with the same arithmetic, others
        are asked time by time)."""
        t = np.asarray(t_s, dtype=float)
        out = []
        for k, intr in enumerate(self.intruders):
            pos = np.full((t.size, 3), np.nan)
            vel = np.full((t.size, 3), np.nan)
            if isinstance(intr, Intruder):
                on = t >= intr.appear_s
                if intr.disappear_s is not None:
                    on &= ~(t > intr.disappear_s)
                pos[on, 0] = intr.north_m + intr.vn_m_s * t[on]
                pos[on, 1] = intr.east_m + intr.ve_m_s * t[on]
                pos[on, 2] = 0.0
                vel[on] = (intr.vn_m_s, intr.ve_m_s, 0.0)
            elif getattr(intr, "kind", None) == "constant_velocity":
                on = t >= intr.appear_s
                if intr.disappear_s is not None:
                    on &= t < intr.disappear_s
                p0 = np.asarray(intr.start_ned_m, dtype=float)
                v = np.asarray(intr.velocity_ned_m_s, dtype=float)
                pos[on] = p0 + v * (t[on] - intr.appear_s)[:, None]
                vel[on] = v
            else:
                for j, tj in enumerate(t):
                    st = intr.state_at(float(tj))
                    if st is not None:
                        pos[j] = np.asarray(st[0], float)[:3]
                        vel[j] = np.asarray(st[1], float)[:3]
            icao = int(getattr(intr, "icao", k))
            out.append((icao, str(getattr(intr, "callsign", "")), pos, vel))
        return out

    def states_at(self, t_s: float) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """(icao, pos_ne (2,), vel_ne (2,)) of each intruder present at ``t_s``."""
        return [(icao, pos[:2], vel[:2]) for icao, _, pos, vel in self.truth_at(t_s)]
