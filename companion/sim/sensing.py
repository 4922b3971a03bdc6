"""The scenario's sensing model in the kinematic loop: ADS-B reports through the real tracker.

Inputs: the scenario's traffic (``TrafficSpec`` s), its :class:`SensingSpec` (range, report
rate, position / velocity noise, latency, dropouts, seed), the origin, the separation band and
the planner's view range; per replan the vehicle time and the ownship position (NED). Output:
the :class:`companion.state.Track` s the planner would get in a flight. Rate: called at every
replan (0.1 s); reports are due every ``1 / adsb_rate_hz``. State: the emitter's schedule and
seeded generator, the tracker's tracks.

The chain is the SITL's, in process: ``fdm.traffic.TrafficEmitter`` draws each report (range
on the true 3-D distance, latency, dropout, Gaussian noise on position and velocity, in that
order, from ``numpy.random.default_rng(sensing.seed)``) and encodes it as an ADSB_VEHICLE
message; ``companion.decode.decode_traffic`` decodes it; ``companion.tracker.Tracker``
validates it and predicts each track at constant velocity from its report to the replan time
(a track with no report for 10 s expires), filtered to the view range and the vertical band.
So a dropout leaves the planner coasting on the last report, latency leaves it a report that
old (the whole seconds of it declared in ``tslc``, as ArduPilot does), and noise moves the
intruder the planner avoids. Same inputs, same tracks.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from companion.decode import decode_traffic
from companion.state import Track
from companion.tracker import Tracker, TrackerConfig
from fdm.traffic import TrafficEmitter
from mission.frames import GeoOrigin

__all__ = ["SensedTraffic", "imperfect"]


def imperfect(sensing: object) -> bool:
    """Does ``sensing`` (a SensingSpec) add noise, latency or dropouts?"""
    return any(
        float(getattr(sensing, k, 0.0) or 0.0) > 0.0
        for k in ("position_noise_m", "velocity_noise_m_s", "latency_s", "dropout_prob")
    )


class SensedTraffic:
    """ADS-B reports of scripted traffic, tracked as a flight's companion tracks them."""

    def __init__(
        self,
        traffic: Sequence[object],
        sensing: object,
        origin: GeoOrigin,
        *,
        separation_band_m: float,
        view_range_m: float,
    ) -> None:
        self.origin = origin
        self.emitter = TrafficEmitter(traffic, sensing, origin)
        self.tracker = Tracker(
            TrackerConfig(view_range_m=float(view_range_m), vertical_band_m=separation_band_m)
        )

    def tracks(self, now_s: float, own_ned_m: np.ndarray) -> list[Track]:
        """Reports due at ``now_s`` taken in, then the live tracks predicted to ``now_s``."""
        own = tuple(float(x) for x in own_ned_m)
        for msg in self.emitter.due(float(now_s), own):
            report = decode_traffic(msg, float(now_s), self.origin)
            self.tracker.update(report, self.origin, own[2], np.asarray(own))
        return list(self.tracker.tracks(float(now_s), np.asarray(own)))
