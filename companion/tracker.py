"""Traffic tracker: ADSB_VEHICLE reports -> validated constant-velocity tracks.

Inputs: :class:`companion.decode.TrafficReport` (SI, geodetic, validity flags decoded, the
MAVLink source that sent it), the local origin (:class:`mission.frames.GeoOrigin`), vehicle
time, and the ownship position (NED: its down fills a missing altitude, its position ranks
tracks for the caps). Outputs: :class:`Track` tuples predicted to ``now_s`` (NED about the
origin), filtered to the view range R_view and the vertical band and capped nearest-first.
Rate: :meth:`Tracker.update` once per report, :meth:`Tracker.tracks` once per replan. State:
per ICAO address the latest accepted report as a track, the source it is bound to and a
restart candidate; the counters (:attr:`Tracker.counters`). Memory is bounded by
``max_tracks`` whatever arrives.

Every report is either accepted (``accepted``) or rejected with exactly one of the reasons
below (:data:`REJECTIONS`; :attr:`Tracker.rejected` gives their counts), checked in this order:

- ``icao_zero``: ICAO address 0; ``own_icao``: our own address (the vehicle's ADS-B out).
- ``no_coords``: ADSB_FLAGS_VALID_COORDS (1) clear — absent flags mean absent data.
- ``nan``: any non-finite number (or a position that converts to one).
- ``out_of_range``: |lat| > 90, |lon| > 180, tslc < 0, and of the fields whose flag says they
  are valid: altitude outside [-1000, 40000] m, heading outside [0, 360)°. A field whose flag is
  clear is not used, so its value is not judged.
- ``implausible_speed``: a valid horizontal speed > ``max_speed_m_s`` (350 m/s, beyond any
  aircraft that shares our airspace) or a valid |vertical speed| > 200 m/s.
- ``stale``: tslc (time since last communication) > the expiry time.
- ``source_conflict``: the ICAO already has a live track bound to another MAVLink source
  (system, component). A track is bound to the source that created it until it expires, so
  two senders using one address cannot make the track jump between them.
- ``out_of_order``: older than the report already held for that ICAO.
- ``teleport``: the position is inconsistent with the track's constant-velocity prediction:
  |p - p_pred| > ``teleport_base_m`` + ½·``max_accel_m_s2``·dt² (+ ``max_speed_m_s``·dt when
  the track's velocity was not reported), dt the time since the track's report. The base (150
  m) covers position noise and the report-time jitter; 20 m/s² (2 g, sustained) bounds a
  manoeuvre. 3-D when both have an altitude, else horizontal. A rejected report becomes the
  ICAO's restart *candidate*; a report consistent with the candidate (same bound) extends it,
  one consistent with the track drops it. When ``restart_reports`` (3) reports in a row agree
  with each other but not with the track, the candidate replaces the track (``restarted``;
  the report counts as accepted): a genuine restart is rejected for at most two reports, while
  an intruder that alternates fake and real positions never moves the track. Without a
  restart the old track expires after ``expiry_s`` anyway.
- ``capacity``: a new ICAO while ``max_tracks`` tracks are held, no nearer to the ownship than
  the farthest of them; when it is nearer, the farthest is dropped (``evicted``) and the new
  one taken. Distances are 3-D from the ownship position given with the report (the origin
  before one is known) to the tracks predicted to the report's time; the farthest is
  re-evaluated after every change of the track set and at least every 0.5 s of vehicle time.

Tracks lacking data are kept, conservatively:
- no ALTITUDE flag (2): the track is taken to be at our altitude (always inside the band),
  counted as ``no_altitude``;
- no HEADING (4) or VELOCITY (8) flag: velocity from the change in position since the previous
  accepted report of that ICAO (if 0.2-10 s earlier), else the previous track's velocity, else
  zero; counted as ``no_velocity``. Vertical speed is used when VELOCITY or
  VERTICAL_VELOCITY_VALID (128) is set, else zero.
- Velocity from heading (course over ground) and horizontal speed: vn = v cos ψ, ve = v sin ψ.
- Prediction: constant velocity from the report's time. Expiry: a track with no accepted
  report for ``expiry_s`` (default 10 s) of vehicle time is dropped (``expired``). Until then it
  coasts on its prediction: a 5 s ADS-B dropout leaves a gap of 5 s plus a report period (and
  any latency) between reports, so an expiry of 5 s would drop the intruder mid-conflict.
- Query filters (``tracks(..., own_ned_m)``): horizontal range > R_view (``filtered_range``) or
  |altitude difference| > the vertical band (``filtered_band``) leave a track out of that answer
  (kept in the tracker); of the rest only the ``max_planner_tracks`` nearest (3-D) are given,
  the others counted as ``capped``. These three count per query (per track left out).
- The band holds (``band_hold_s``, default 3 s): a track that was inside the vertical band at
  a query within the last ``band_hold_s`` of vehicle time is still given when its altitude
  now puts it outside (counted as ``band_held`` per query). One report's altitude noise
  must not take an intruder near the band's edge out of the planner's view and put it back
  at the next report: with 13 m of noise an intruder 19.5 m below flickered out of 163 of
  538 replans (a campaign encounter, 46 times in and out), and every replan started its
  search over. Three seconds are three reports in a row at 1 Hz, the slowest ADS-B rate the
  default encounter model draws; an intruder that really leaves the band is avoided that
  much longer. A track never seen inside the band is not held (0: no hold).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from companion.decode import TrafficReport
from companion.state import Track
from mission.frames import GeoOrigin, geodetic_to_ned

__all__ = ["REJECTIONS", "Track", "Tracker", "TrackerConfig"]

#: Every reason a report can be rejected for, in the order they are checked.
REJECTIONS = (
    "icao_zero",
    "own_icao",
    "no_coords",
    "nan",
    "out_of_range",
    "implausible_speed",
    "stale",
    "source_conflict",
    "out_of_order",
    "teleport",
    "capacity",
)

_FARTHEST_REFRESH_S = 0.5


@dataclass(frozen=True)
class TrackerConfig:
    """Tracker settings (metres, seconds of vehicle time; see the module docstring)."""

    own_icao: int | None = None
    expiry_s: float = 10.0
    view_range_m: float = math.inf
    vertical_band_m: float = math.inf
    max_speed_m_s: float = 350.0
    max_vertical_speed_m_s: float = 200.0
    teleport_base_m: float = 150.0
    max_accel_m_s2: float = 20.0
    restart_reports: int = 3
    max_tracks: int = 64
    max_planner_tracks: int = 16
    band_hold_s: float = 3.0

    def __post_init__(self) -> None:
        if not self.expiry_s > 0.0:
            raise ValueError(f"TrackerConfig.expiry_s must be > 0, got {self.expiry_s}")
        if not self.view_range_m > 0.0:
            raise ValueError(f"TrackerConfig.view_range_m must be > 0, got {self.view_range_m}")
        if not self.vertical_band_m >= 0.0:
            raise ValueError(
                f"TrackerConfig.vertical_band_m must be >= 0, got {self.vertical_band_m}"
            )
        if not self.band_hold_s >= 0.0:
            raise ValueError(f"TrackerConfig.band_hold_s must be >= 0, got {self.band_hold_s}")
        for name in ("max_speed_m_s", "max_vertical_speed_m_s", "teleport_base_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"TrackerConfig.{name} must be > 0, got {getattr(self, name)}")
        if not self.max_accel_m_s2 >= 0.0:
            raise ValueError(
                f"TrackerConfig.max_accel_m_s2 must be >= 0, got {self.max_accel_m_s2}"
            )
        for name in ("restart_reports", "max_tracks", "max_planner_tracks"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"TrackerConfig.{name} must be >= 1, got {getattr(self, name)}")


def _kinematics(track: Track) -> tuple[float, ...]:
    """(t, n, e, d, vn, ve, vd) of a track as floats, for the per-report arithmetic."""
    return (track.t_s, *track.position_ned_m.tolist(), *track.velocity_ned_m_s.tolist())


class _Entry:
    """What the tracker holds for one ICAO: the track (and its kinematics as floats), the
    source it is bound to, the restart candidate (a track built from rejected 'teleported'
    reports, with their count) and the last query time it was inside the vertical band."""

    __slots__ = ("track", "kin", "source", "candidate", "candidate_reports", "in_band_s")

    def __init__(self, track: Track, source) -> None:
        self.source = source
        self.in_band_s = -math.inf
        self.candidate: Track | None = None
        self.candidate_reports = 0
        self.set(track)

    def set(self, track: Track) -> None:
        self.track = track
        self.kin = _kinematics(track)


def _in_range(r: TrafficReport) -> bool:
    return (
        -90.0 <= r.lat_deg <= 90.0
        and -180.0 <= r.lon_deg <= 180.0
        and r.tslc_s >= 0.0
        and (not r.altitude_valid or -1000.0 <= r.alt_m <= 40000.0)
        and (not r.heading_valid or 0.0 <= r.heading_rad < 2.0 * math.pi)
    )


def _vertical_valid(r: TrafficReport) -> bool:
    return r.velocity_valid or r.vertical_velocity_valid


class Tracker:
    """Validated ADS-B tracks keyed by ICAO address (see the module docstring for the rules)."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.counters: Counter[str] = Counter()
        self._entries: dict[int, _Entry] = {}
        self._farthest: tuple[int, float, float] | None = None  # (icao, distance, at time)

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def rejected(self) -> dict[str, int]:
        """Rejected reports by reason (every reason of :data:`REJECTIONS`, zeros included)."""
        return {reason: self.counters[reason] for reason in REJECTIONS}

    def _reject(self, reason: str) -> bool:
        self.counters[reason] += 1
        return False

    def _validate(self, report: TrafficReport) -> str | None:
        """The rejection reason of the checks that need no track, or None."""
        cfg = self.config
        if report.icao == 0:
            return "icao_zero"
        if cfg.own_icao is not None and report.icao == cfg.own_icao:
            return "own_icao"
        if not report.coords_valid:
            return "no_coords"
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
            return "nan"
        if not _in_range(report):
            return "out_of_range"
        if report.velocity_valid and report.hor_speed_m_s > cfg.max_speed_m_s:
            return "implausible_speed"
        if _vertical_valid(report) and abs(report.ver_speed_up_m_s) > cfg.max_vertical_speed_m_s:
            return "implausible_speed"
        if report.tslc_s > cfg.expiry_s:
            return "stale"
        return None

    def update(
        self,
        report: TrafficReport,
        origin: GeoOrigin,
        own_down_m: float | None = None,
        own_ned_m=None,
    ) -> bool:
        """Take one report; True when accepted. ``own_down_m`` fills a missing altitude;
        ``own_ned_m`` (3,) is the ownship position the track cap ranks by (None: the origin)."""
        cfg = self.config
        reason = self._validate(report)
        if reason is not None:
            return self._reject(reason)
        entry = self._entries.get(report.icao)
        if entry is not None and report.time_s - entry.track.t_s > cfg.expiry_s:
            self._drop(report.icao)  # it would have expired at the next query
            self.counters["expired"] += 1
            entry = None
        if entry is not None and entry.source != report.source:
            return self._reject("source_conflict")
        if entry is not None and report.time_s < entry.track.t_s:
            return self._reject("out_of_order")

        position = self._position(report, origin, own_down_m)
        if not all(math.isfinite(x) for x in position):
            return self._reject("nan")

        if entry is not None:
            previous = entry.track
            if not self._consistent(entry.kin, previous, report, position):
                return self._teleported(entry, report, position)
            entry.candidate, entry.candidate_reports = None, 0
            entry.set(self._track(report, position, previous))
        else:
            own = self._own(own_ned_m)
            if len(self._entries) >= cfg.max_tracks and not self._make_room(
                report.time_s, own, math.dist(position, own)
            ):
                return self._reject("capacity")
            self._entries[report.icao] = _Entry(self._track(report, position, None), report.source)
            self._farthest = None
        return self._accepted(report)

    def _accepted(self, report: TrafficReport) -> bool:
        self.counters["accepted"] += 1
        if not report.altitude_valid:
            self.counters["no_altitude"] += 1
        if not (report.heading_valid and report.velocity_valid):
            self.counters["no_velocity"] += 1
        return True

    # -- update, step by step -----------------------------------------------------------------
    @staticmethod
    def _position(report: TrafficReport, origin: GeoOrigin, own_down_m) -> tuple[float, ...]:
        altitude_valid = report.altitude_valid
        alt_amsl = report.alt_m if altitude_valid else origin.alt_amsl_m
        n, e, d = geodetic_to_ned(report.lat_deg, report.lon_deg, alt_amsl, origin)
        if not altitude_valid:
            ok = own_down_m is not None and math.isfinite(own_down_m)
            d = own_down_m if ok else 0.0
        return (float(n), float(e), float(d))

    def _track(self, report: TrafficReport, position, previous: Track | None) -> Track:
        """The track a report makes; ``previous`` (the track it extends) estimates a velocity
        the report lacks."""
        velocity_valid = report.heading_valid and report.velocity_valid
        if velocity_valid:
            v, psi = report.hor_speed_m_s, report.heading_rad
            vn, ve = v * math.cos(psi), v * math.sin(psi)
        else:
            vn = ve = 0.0
            if previous is not None:
                dt = report.time_s - previous.t_s
                if 0.2 <= dt <= 10.0:
                    pn, pe = previous.position_ned_m[:2].tolist()
                    vn, ve = (position[0] - pn) / dt, (position[1] - pe) / dt
                else:
                    vn, ve = previous.velocity_ned_m_s[:2]
        altitude_valid = report.altitude_valid
        vd = -report.ver_speed_up_m_s if _vertical_valid(report) and altitude_valid else 0.0
        return Track(
            icao=report.icao,
            callsign=report.callsign,
            t_s=report.time_s,
            position_ned_m=np.array(position, dtype=float),
            velocity_ned_m_s=np.array([float(vn), float(ve), float(vd)]),
            altitude_valid=altitude_valid,
            velocity_valid=velocity_valid,
        )

    def teleport_bound_m(self, dt_s: float, velocity_reported: bool) -> float:
        """How far (m) a report ``dt_s`` after a track may lie from its prediction."""
        cfg = self.config
        bound = cfg.teleport_base_m + 0.5 * cfg.max_accel_m_s2 * dt_s * dt_s
        return bound if velocity_reported else bound + cfg.max_speed_m_s * dt_s

    def _consistent(self, kin, track: Track, report: TrafficReport, position) -> bool:
        """Is ``position`` (of ``report``) within the teleport bound of ``track``'s prediction
        (``kin``: its kinematics as floats)?"""
        t, n, e, d, vn, ve, vd = kin
        dt = max(report.time_s - t, 0.0)
        en = position[0] - (n + vn * dt)
        ee = position[1] - (e + ve * dt)
        if track.altitude_valid and report.altitude_valid:
            error = math.sqrt(en * en + ee * ee + (position[2] - (d + vd * dt)) ** 2)
        else:
            error = math.hypot(en, ee)
        return error <= self.teleport_bound_m(dt, track.velocity_valid)

    def _teleported(self, entry: _Entry, report: TrafficReport, position) -> bool:
        candidate = entry.candidate
        if candidate is not None and report.time_s >= candidate.t_s:
            if self._consistent(_kinematics(candidate), candidate, report, position):
                entry.candidate = self._track(report, position, candidate)
                entry.candidate_reports += 1
                if entry.candidate_reports >= self.config.restart_reports:
                    entry.set(entry.candidate)
                    entry.candidate, entry.candidate_reports = None, 0
                    self._farthest = None
                    self.counters["restarted"] += 1
                    return self._accepted(report)
                return self._reject("teleport")
        entry.candidate = self._track(report, position, None)
        entry.candidate_reports = 1
        return self._reject("teleport")

    # -- the track cap ------------------------------------------------------------------------
    @staticmethod
    def _own(own_ned_m) -> tuple[float, float, float]:
        if own_ned_m is None:
            return (0.0, 0.0, 0.0)
        n, e, d = (float(x) for x in own_ned_m)
        return (n, e, d) if all(math.isfinite(x) for x in (n, e, d)) else (0.0, 0.0, 0.0)

    def _make_room(self, t_s: float, own, distance_m: float) -> bool:
        """Full: drop the farthest track if the new one (at ``distance_m``) is nearer."""
        far = self._farthest
        if far is None or abs(t_s - far[2]) > _FARTHEST_REFRESH_S:
            on, oe, od = own
            best_icao, best = None, -1.0
            for icao, entry in self._entries.items():
                t, n, e, d, vn, ve, vd = entry.kin
                dt = t_s - t
                dist = math.sqrt(
                    (n + vn * dt - on) ** 2 + (e + ve * dt - oe) ** 2 + (d + vd * dt - od) ** 2
                )
                if dist > best:
                    best_icao, best = icao, dist
            far = self._farthest = (best_icao, best, t_s)
        if not distance_m < far[1]:
            return False
        self._drop(far[0])
        self.counters["evicted"] += 1
        return True

    def _drop(self, icao: int) -> None:
        del self._entries[icao]
        self._farthest = None

    # -- queries ------------------------------------------------------------------------------
    def expire(self, now_s: float) -> None:
        """Drop tracks with no report for more than ``expiry_s`` of vehicle time."""
        limit = self.config.expiry_s
        for icao in [i for i, e in self._entries.items() if now_s - e.track.t_s > limit]:
            self._drop(icao)
            self.counters["expired"] += 1

    def tracks(self, now_s: float, own_ned_m=None) -> tuple[Track, ...]:
        """Live tracks predicted to ``now_s``, sorted by ICAO.

        With ``own_ned_m`` (3,) the answer keeps only tracks inside R_view (horizontal) and the
        vertical band (a track without altitude is taken to be at our altitude; one inside it
        within the last ``band_hold_s`` is held), and of those the ``max_planner_tracks``
        nearest (3-D).
        """
        self.expire(now_s)
        out = []
        own = None if own_ned_m is None else np.asarray(own_ned_m, dtype=float)
        cfg = self.config
        for icao in sorted(self._entries):
            entry = self._entries[icao]
            track = entry.track.predict(now_s)
            if own is not None:
                rel = track.position_ned_m - own
                if math.hypot(rel[0], rel[1]) > cfg.view_range_m:
                    self.counters["filtered_range"] += 1
                    continue
                if not track.altitude_valid or abs(rel[2]) <= cfg.vertical_band_m:
                    entry.in_band_s = now_s
                elif now_s - entry.in_band_s <= cfg.band_hold_s:
                    self.counters["band_held"] += 1
                else:
                    self.counters["filtered_band"] += 1
                    continue
            out.append(track)
        cap = self.config.max_planner_tracks
        if own is not None and len(out) > cap:
            by_distance = sorted(out, key=lambda t: float(np.linalg.norm(t.position_ned_m - own)))
            self.counters["capped"] += len(out) - cap
            out = sorted(by_distance[:cap], key=lambda t: t.icao)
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
