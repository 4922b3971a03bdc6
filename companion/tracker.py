"""Traffic tracker: ADSB_VEHICLE reports -> validated constant-velocity tracks.

Inputs: :class:`companion.decode.TrafficReport` (SI, geodetic, validity flags decoded), the local
origin (:class:`mission.frames.GeoOrigin`), vehicle time ``now_s`` and the ownship position.
Outputs: :class:`Track` tuples predicted to ``now_s`` (NED about the origin), filtered to the
view range R_view and the vertical band. Rate: :meth:`Tracker.update` once per report,
:meth:`Tracker.tracks` once per replan. State: the latest accepted report per ICAO address and
the rejection counters (:attr:`Tracker.counters`).

Rules (each rejection has its own counter, named below):

- ``icao_zero``: ICAO address 0; ``own_icao``: our own address (the vehicle's ADS-B out).
- ``no_coords``: ADSB_FLAGS_VALID_COORDS (1) clear — absent flags mean absent data.
- ``nan``: any non-finite number; ``out_of_range``: |lat| > 90, |lon| > 180, altitude outside
  [-1000, 40000] m, heading >= 360°, speed > 600 m/s, |vertical speed| > 200 m/s.
- ``stale``: tslc (time since last communication) > the expiry time.
- ``out_of_order``: older than the report already held for that ICAO.
Tracks lacking data are kept, conservatively:
- no ALTITUDE flag (2): the track is taken to be at our altitude (always inside the band),
  counted as ``no_altitude``;
- no HEADING (4) or VELOCITY (8) flag: velocity from the change in position since the previous
  accepted report of that ICAO (if 0.2-10 s earlier), else the previous track's velocity, else
  zero; counted as ``no_velocity``. Vertical speed is used when VELOCITY or
  VERTICAL_VELOCITY_VALID (128) is set, else zero.
- Velocity from heading (course over ground) and horizontal speed: vn = v cos ψ, ve = v sin ψ.
- Prediction: constant velocity from the report's time. Expiry: a track with no report for
  ``expiry_s`` (default 10 s) of vehicle time is dropped (``expired``). Until then it coasts
  on its prediction: a 5 s ADS-B dropout leaves a gap of 5 s plus a report period (and any
  latency) between reports, so an expiry of 5 s would drop the intruder mid-conflict.
- Query filters (``tracks(..., own_ned_m)``): horizontal range > R_view (``filtered_range``) or
  |altitude difference| > the vertical band (``filtered_band``) leave a track out of that answer
  (kept in the tracker); these two count per query.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from companion.decode import TrafficReport
from companion.state import Track
from mission.frames import GeoOrigin, geodetic_to_ned

__all__ = ["Track", "Tracker", "TrackerConfig"]


@dataclass(frozen=True)
class TrackerConfig:
    """Tracker settings (metres, seconds of vehicle time)."""

    own_icao: int | None = None
    expiry_s: float = 10.0
    view_range_m: float = math.inf
    vertical_band_m: float = math.inf

    def __post_init__(self) -> None:
        if not self.expiry_s > 0.0:
            raise ValueError(f"TrackerConfig.expiry_s must be > 0, got {self.expiry_s}")
        if not self.view_range_m > 0.0:
            raise ValueError(f"TrackerConfig.view_range_m must be > 0, got {self.view_range_m}")
        if not self.vertical_band_m >= 0.0:
            raise ValueError(
                f"TrackerConfig.vertical_band_m must be >= 0, got {self.vertical_band_m}"
            )


def _in_range(r: TrafficReport) -> bool:
    return (
        -90.0 <= r.lat_deg <= 90.0
        and -180.0 <= r.lon_deg <= 180.0
        and -1000.0 <= r.alt_m <= 40000.0
        and 0.0 <= r.heading_rad < 2.0 * math.pi
        and 0.0 <= r.hor_speed_m_s <= 600.0
        and abs(r.ver_speed_up_m_s) <= 200.0
        and r.tslc_s >= 0.0
    )


class Tracker:
    """Validated ADS-B tracks keyed by ICAO address (see the module docstring for the rules)."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.counters: Counter[str] = Counter()
        self._tracks: dict[int, Track] = {}

    def __len__(self) -> int:
        return len(self._tracks)

    def _reject(self, reason: str) -> bool:
        self.counters[reason] += 1
        return False

    def update(
        self, report: TrafficReport, origin: GeoOrigin, own_down_m: float | None = None
    ) -> bool:
        """Take one report; True when accepted. ``own_down_m`` fills a missing altitude."""
        cfg = self.config
        if report.icao == 0:
            return self._reject("icao_zero")
        if cfg.own_icao is not None and report.icao == cfg.own_icao:
            return self._reject("own_icao")
        if not report.coords_valid:
            return self._reject("no_coords")
        numbers = (
            report.time_s,
            report.lat_deg,
            report.lon_deg,
            report.alt_m,
            report.heading_rad,
            report.hor_speed_m_s,
            report.ver_speed_up_m_s,
            report.tslc_s,
        )
        if not all(math.isfinite(v) for v in numbers):
            return self._reject("nan")
        if not _in_range(report):
            return self._reject("out_of_range")
        if report.tslc_s > cfg.expiry_s:
            return self._reject("stale")
        previous = self._tracks.get(report.icao)
        if previous is not None and report.time_s < previous.t_s:
            return self._reject("out_of_order")

        altitude_valid = report.altitude_valid
        alt_amsl = report.alt_m if altitude_valid else origin.alt_amsl_m
        n, e, d = geodetic_to_ned(report.lat_deg, report.lon_deg, alt_amsl, origin)
        if not altitude_valid:
            self.counters["no_altitude"] += 1
            d = own_down_m if own_down_m is not None and math.isfinite(own_down_m) else 0.0
        position = np.array([float(n), float(e), float(d)])

        velocity_valid = report.heading_valid and report.velocity_valid
        if velocity_valid:
            v, psi = report.hor_speed_m_s, report.heading_rad
            vn, ve = v * math.cos(psi), v * math.sin(psi)
        else:
            self.counters["no_velocity"] += 1
            vn = ve = 0.0
            if previous is not None:
                dt = report.time_s - previous.t_s
                if 0.2 <= dt <= 10.0:
                    vn, ve = (position[:2] - previous.position_ned_m[:2]) / dt
                else:
                    vn, ve = previous.velocity_ned_m_s[:2]
        vertical_valid = report.velocity_valid or report.vertical_velocity_valid
        vd = -report.ver_speed_up_m_s if vertical_valid and altitude_valid else 0.0

        self._tracks[report.icao] = Track(
            icao=report.icao,
            callsign=report.callsign,
            t_s=report.time_s,
            position_ned_m=position,
            velocity_ned_m_s=np.array([float(vn), float(ve), float(vd)]),
            altitude_valid=altitude_valid,
            velocity_valid=velocity_valid,
        )
        self.counters["accepted"] += 1
        return True

    def expire(self, now_s: float) -> None:
        """Drop tracks with no report for more than ``expiry_s`` of vehicle time."""
        limit = self.config.expiry_s
        for icao in [i for i, t in self._tracks.items() if now_s - t.t_s > limit]:
            del self._tracks[icao]
            self.counters["expired"] += 1

    def tracks(self, now_s: float, own_ned_m=None) -> tuple[Track, ...]:
        """Live tracks predicted to ``now_s``, sorted by ICAO.

        With ``own_ned_m`` (3,) the answer keeps only tracks inside R_view (horizontal) and the
        vertical band; a track without altitude is taken to be at our altitude.
        """
        self.expire(now_s)
        out = []
        for icao in sorted(self._tracks):
            track = self._tracks[icao].predict(now_s)
            if own_ned_m is not None:
                own = np.asarray(own_ned_m, dtype=float)
                rel = track.position_ned_m - own
                if math.hypot(rel[0], rel[1]) > self.config.view_range_m:
                    self.counters["filtered_range"] += 1
                    continue
                if track.altitude_valid and abs(rel[2]) > self.config.vertical_band_m:
                    self.counters["filtered_band"] += 1
                    continue
            out.append(track)
        return tuple(out)

    def nearest(self, now_s: float, own_ned_m) -> tuple[Track, float] | None:
        """The nearest live track (3-D distance, m) to ``own_ned_m``, or None."""
        best = None
        own = np.asarray(own_ned_m, dtype=float)
        for track in self.tracks(now_s):
            dist = float(np.linalg.norm(track.position_ned_m - own))
            if best is None or dist < best[1]:
                best = (track, dist)
        return best
