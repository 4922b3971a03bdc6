"""Outcome scoring of a flight from its SITL truth log -> the ``summary.json`` dict.

Input: a :class:`mission.truth.TruthLog` (or a path to one), optional replanning statistics
and the wall-clock duration (the truth log knows neither). Output: a JSON-able dict with
every ``summary.json`` key of DESIGN.md plus a few diagnostics. Stateless, deterministic.

Definitions (all horizontal geometry in the local NED frame of the log's origin):

- **Separation** to an intruder at a time is the horizontal distance ownship-intruder, counted
  only while the vertical separation is under ``separation_band_m`` (header; default 30 m;
  strictly under). Between two consecutive truth samples where the intruder is present and
  within the band at both, both aircraft move linearly, so the closest approach inside the
  interval is computed exactly (a fast pass between samples is not missed); the band itself
  is evaluated at the samples. ``min_separation_m`` is the minimum over intruders and time;
  ``None`` when no intruder was ever inside the band (in particular with no traffic).
- A **loss of separation** is an episode — a maximal contiguous stretch of time, per
  intruder — with separation < ``safe_radius_m`` (strictly, with a 1 µm floating-point
  tolerance: a pass at exactly R_safe is not a loss). The intruder leaving the band, or
  disappearing, ends an episode. ``losses_of_separation`` counts episodes over all intruders.
- A **no-fly-zone incursion** is an episode, per zone, with the aircraft position strictly
  inside the zone itself (no inflation by ``safe_radius_m``: the companion keeps its own
  margins, scoring judges the zone as drawn; the boundary is outside). Between samples the
  straight segment is tested exactly, so an incursion that clips a polygon corner between
  two samples outside counts. ``min_nfz_clearance_m`` reports the smallest signed distance
  to any zone boundary at the samples (negative = deepest penetration; ``None`` without zones).
- A **waypoint is reached** when the flown track (linearly interpolated between samples)
  comes within its ``acceptance_radius_m`` (distance <=), in order: waypoint i+1 only counts
  after waypoint i was reached. ``waypoints[0]`` is the start and is not scored (header
  ``first_scored_waypoint``, default 1). ``mission_complete`` = all scored waypoints reached.
- **Flown curvature** is kappa = |v x a| / |v|^3 of the horizontal truth track, using the
  logged ground velocity (positions differentiated where it is missing) and an acceleration
  from a Savitzky-Golay derivative (quadratic, 1.0 s window) on a uniform time grid: this
  removes sample noise while a steady turn keeps its curvature (bias ~ (omega*T)^2/6, < 0.5%
  for a J3Cub turn). Samples below 5 m/s ground speed are ignored.
  ``max_flown_curvature_per_m`` is the maximum and ``flown_length_m`` the horizontal length of
  the sampled track, both over the **mission window**: from the first sample until the last
  waypoint is reached (the whole log when the mission is not complete) — what the autopilot
  flies after the hand-back (its own loiter) is not the path that was planned and flown.
- ``sim_seconds`` is the span of sample times; ``wall_seconds`` and the replan figures come
  from the arguments (``None`` when not given). ``replan_stats``: a mapping with ``replans``,
  ``infeasible_replans`` and either ``replan_ms`` (the durations) or ``replan_ms_p50`` /
  ``replan_ms_p99``; percentiles are numpy's linear-interpolation percentiles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import savgol_filter

from mission.conventions import DEFAULT_ACCEPTANCE_RADIUS_M
from mission.truth import IntruderTrack, TruthLog, read_truth_log
from mission.zones import CircleZone, PolygonZone, ZoneSet

__all__ = [
    "SUMMARY_KEYS",
    "score",
    "summary_ok",
    "separation_episodes",
    "zone_episodes",
    "waypoints_reached",
    "flown_curvature",
    "replan_stats_from_records",
]

SUMMARY_KEYS = (
    "scenario",
    "mission_complete",
    "waypoints_reached",
    "waypoints_total",
    "min_separation_m",
    "safe_radius_m",
    "losses_of_separation",
    "nfz_incursions",
    "max_flown_curvature_per_m",
    "flown_length_m",
    "replans",
    "infeasible_replans",
    "replan_ms_p50",
    "replan_ms_p99",
    "sim_seconds",
    "wall_seconds",
)
SEPARATION_TOL_M = 1e-6
CURVATURE_WINDOW_S = 1.0
CURVATURE_MIN_SPEED_M_S = 5.0


# ----------------------------------------------------------------------------- separation


def separation_episodes(
    own_ne: np.ndarray,
    track: IntruderTrack,
    own_down: np.ndarray,
    safe_radius_m: float,
    band_m: float,
) -> tuple[int, float | None]:
    """(loss episodes, min separation or None) for one intruder.

    ``own_ne`` (T, 2) and ``own_down`` (T,) are the ownship at every log sample; the track
    indexes them with ``sample_index``.

    The check points are, in time order, each sample and the exact closest approach inside
    each interval whose two ends are consecutive in-band samples (a gap in ``sample_index``
    is a break). The samples are vectorised; an interval's closest approach is computed by
    the scalar formula only where it can matter: where it may be under the loss threshold
    without both ends already being losses, or may be the minimum. Elsewhere it is a
    non-loss between two non-losses, or a loss between two losses, and above the minimum,
    so leaving it out changes neither figure (:func:`_interval_candidates`).
    """
    idx = track.sample_index
    rel = track.ned_m[:, :2] - own_ne[idx]
    dz = track.ned_m[:, 2] - own_down[idx]
    inband = np.abs(dz) < band_m
    d = np.hypot(rel[:, 0], rel[:, 1])
    n = len(idx)
    if n == 0:
        return 0, None
    thr = safe_radius_m - SEPARATION_TOL_M
    consecutive = np.zeros(n, dtype=bool)
    consecutive[1:] = idx[1:] == idx[:-1] + 1
    interval = np.zeros(n, dtype=bool)  # interval (k-1, k) with both ends in band
    interval[1:] = consecutive[1:] & inband[1:] & inband[:-1]
    sample_vals = d[inband]
    sample_vals = sample_vals[~np.isnan(sample_vals)]  # a NaN never is the minimum
    best = float(sample_vals.min()) if sample_vals.size else math.inf
    # flags of the check points, three slots per sample: break, interval, sample
    present = np.zeros(3 * n, dtype=bool)
    loss = np.zeros(3 * n, dtype=bool)
    present[3::3] = ~consecutive[1:]
    present[2::3] = True
    loss[2::3] = inband & (d < thr)
    for k in _interval_candidates(rel, d, np.flatnonzero(interval), thr, best):
        # the closest approach inside the interval, exactly as the per-sample form
        r0, dr = rel[k - 1], rel[k] - rel[k - 1]
        den = float(dr @ dr)
        if den > 0:
            s = -float(r0 @ dr) / den
            if 0.0 < s < 1.0:
                c = float(np.hypot(*(r0 + s * dr)))
                best = min(best, c)
                present[3 * k + 1] = True
                loss[3 * k + 1] = c < thr
    flags = loss[present]
    episodes = int(flags[0]) + int(np.count_nonzero(flags[1:] & ~flags[:-1]))
    return episodes, (None if math.isinf(best) else best)


def _interval_candidates(
    rel: np.ndarray, d: np.ndarray, ks: np.ndarray, thr: float, best: float
) -> np.ndarray:
    """The intervals ``ks`` (ends k-1, k) whose closest approach can change the episodes or
    the minimum ``best`` of the samples.

    An approximate closest approach over the closed segment (vectorised; off the scalar
    value by a few ulps of the distances) is compared with a margin of 1e-7 of the
    distances: an interval is left out only when it is certainly at or above both the loss
    threshold ``thr`` and ``best`` (its ends are then no losses either: the closest approach
    is at most the nearer end), or certainly at or above ``best`` with both ends certainly
    losses (then so is the interval). NaN anywhere keeps the interval.
    """
    if ks.size == 0:
        return ks
    r0 = rel[ks - 1]
    dr = rel[ks] - r0
    den = dr[:, 0] * dr[:, 0] + dr[:, 1] * dr[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.clip(-(r0[:, 0] * dr[:, 0] + r0[:, 1] * dr[:, 1]) / den, 0.0, 1.0)
    s = np.where(den > 0, s, 0.0)
    approx = np.hypot(r0[:, 0] + s * dr[:, 0], r0[:, 1] + s * dr[:, 1])
    d0, d1 = d[ks - 1], d[ks]
    margin = 1e-7 * (d0 + d1 + abs(thr)) + 1e-9
    both_losses = (d0 < thr - margin) & (d1 < thr - margin)
    keep = ~(approx > best + margin) | (~(approx > thr + margin) & ~both_losses)
    return ks[keep]


# ----------------------------------------------------------------------------- zones


def zone_episodes(own_ne: np.ndarray, zone: CircleZone | PolygonZone) -> int:
    """Incursion episodes of the sampled track (T, 2) into one zone (segments exact)."""
    if len(own_ne) == 0:
        return 0
    a, b = own_ne[:-1], own_ne[1:]
    lo, hi = zone.bbox
    near = np.all((np.minimum(a, b) <= hi) & (np.maximum(a, b) >= lo), axis=1)
    enters = np.zeros(len(a), dtype=bool)
    if near.any():
        enters[near] = zone.segments_enter(a[near], b[near])
    # runs of True over [p0, s01, p1, s12, ...]: samples and the open segments between them
    flags = np.empty(2 * len(own_ne) - 1, dtype=bool)
    flags[0::2] = zone.contains(own_ne)
    flags[1::2] = enters
    return int(flags[0]) + int(np.count_nonzero(flags[1:] & ~flags[:-1]))


def _zones_from_header(header: Mapping[str, Any]) -> list[CircleZone | PolygonZone]:
    zones: list[CircleZone | PolygonZone] = []
    for i, z in enumerate(header.get("no_fly_zones") or ()):
        if "circle" in z:
            c = z["circle"]
            zones.append(CircleZone(float(c["north_m"]), float(c["east_m"]), float(c["radius_m"])))
        elif "polygon" in z:
            zones.append(PolygonZone(tuple((float(n), float(e)) for n, e in z["polygon"])))
        else:
            raise ValueError(f"truth header no_fly_zones[{i}]: neither circle nor polygon")
    return zones


# ----------------------------------------------------------------------------- waypoints


def waypoints_reached(
    t_s: np.ndarray,
    own_ne: np.ndarray,
    waypoints_ne: np.ndarray,
    radii_m: np.ndarray,
) -> list[float]:
    """Times at which the waypoints (n, 2) were reached in order (len <= n).

    The track (T, 2) is linear between samples; a waypoint is reached at the first point
    within its radius after the previous waypoint was reached.

    The segments are walked in order with the scalar test of :func:`_reach_in_segment`, but
    only those that can reach the current waypoint (:func:`_segment_candidates`): the others
    leave it unreached, so skipping them changes nothing.
    """
    times: list[float] = []
    j = 0
    n = len(waypoints_ne)
    if n == 0 or len(own_ne) == 0:
        return times
    if np.hypot(*(own_ne[0] - waypoints_ne[0])) <= radii_m[0]:
        times.append(float(t_s[0]))
        j = 1
    pts = np.asarray(own_ne, dtype=float)
    a, ab = pts[:-1], pts[1:] - pts[:-1]
    k = 1  # the next segment (samples k-1, k) to walk
    while j < n and k < len(own_ne):
        for c in _segment_candidates(a[k - 1 :], ab[k - 1 :], waypoints_ne[j], radii_m[j]):
            j_next = _reach_in_segment(t_s, own_ne, waypoints_ne, radii_m, k + int(c), j, times)
            if j_next > j:
                j, k = j_next, k + int(c) + 1
                break
        else:  # no segment left reaches waypoint j
            break
    return times


def _reach_in_segment(
    t_s: np.ndarray,
    own_ne: np.ndarray,
    waypoints_ne: np.ndarray,
    radii_m: np.ndarray,
    k: int,
    j: int,
    times: list[float],
) -> int:
    """Walk segment k (samples k-1, k) from its start with waypoint j next: the times of the
    waypoints reached on it are appended to ``times``; returns the next waypoint."""
    n = len(waypoints_ne)
    a, b = own_ne[k - 1], own_ne[k]
    ab = b - a
    s0 = 0.0
    while j < n:
        w, r = waypoints_ne[j], radii_m[j]
        # smallest s in [s0, 1] with |a + s ab - w| <= r
        aw = a - w
        qa = float(ab @ ab)
        qb = 2.0 * float(aw @ ab)
        qc = float(aw @ aw) - r * r
        if float(np.hypot(*(a + s0 * ab - w))) <= r:
            s = s0
        elif qa == 0.0:
            break
        else:
            disc = qb * qb - 4 * qa * qc
            if disc < 0:
                break
            s = (-qb - math.sqrt(disc)) / (2 * qa)
            if s < s0 or s > 1.0:
                break
        times.append(float(t_s[k - 1] + s * (t_s[k] - t_s[k - 1])))
        j += 1
        s0 = s
    return j


def _segment_candidates(a: np.ndarray, ab: np.ndarray, w: np.ndarray, r: float) -> np.ndarray:
    """Indices of the segments ``a + s ab`` (s in [0, 1]) that may come within ``r`` of ``w``.

    The distance of each segment to ``w`` (vectorised, off the scalar test by a few ulps) is
    compared with |r| (the scalar quadratic only sees r * r) plus a margin of 1e-6 of the
    distances; NaN anywhere keeps a segment, as do segments too short (0 < |ab|^2 < 1e-200)
    for the error bound.
    """
    w = np.asarray(w, dtype=float)
    qa = ab[:, 0] * ab[:, 0] + ab[:, 1] * ab[:, 1]
    aw = w - a
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.clip((aw[:, 0] * ab[:, 0] + aw[:, 1] * ab[:, 1]) / qa, 0.0, 1.0)
    s = np.where(qa > 0, s, 0.0)
    dist = np.hypot(aw[:, 0] - s * ab[:, 0], aw[:, 1] - s * ab[:, 1])
    r = abs(float(r))
    margin = 1e-6 * (r + np.hypot(aw[:, 0], aw[:, 1]) + np.sqrt(qa)) + 1e-9
    tiny = (qa < 1e-200) & np.any(ab != 0, axis=1)
    return np.flatnonzero(~(dist > r + margin) | tiny)


# ----------------------------------------------------------------------------- curvature


def flown_curvature(t_s: np.ndarray, vel_ne: np.ndarray, pos_ne: np.ndarray) -> np.ndarray:
    """Curvature (M,) 1/m of the horizontal track on a uniform grid (see module docstring).

    ``t_s`` (T,), ``vel_ne`` (T, 2) ground velocity (NaN rows are replaced by differentiated
    positions), ``pos_ne`` (T, 2). Points slower than 5 m/s are dropped.
    """
    if len(t_s) < 3:
        return np.zeros(0)
    v = np.array(vel_ne, dtype=float)
    bad = ~np.all(np.isfinite(v), axis=1)
    if bad.any():
        dv = np.column_stack([np.gradient(pos_ne[:, i], t_s) for i in range(2)])
        v[bad] = dv[bad]
    dt = float(np.median(np.diff(t_s)))
    if not dt > 0:
        return np.zeros(0)
    grid = np.arange(t_s[0], t_s[-1] + 0.5 * dt, dt)
    vg = np.column_stack([np.interp(grid, t_s, v[:, i]) for i in range(2)])
    win = int(round(CURVATURE_WINDOW_S / dt)) | 1
    win = max(win, 5)
    if len(grid) < win:
        win = len(grid) if len(grid) % 2 else len(grid) - 1
    if win < 3:
        return np.zeros(0)
    poly = min(2, win - 1)
    vs = savgol_filter(vg, win, poly, axis=0, mode="interp")
    acc = savgol_filter(vg, win, poly, deriv=1, delta=dt, axis=0, mode="interp")
    speed = np.hypot(vs[:, 0], vs[:, 1])
    keep = speed >= CURVATURE_MIN_SPEED_M_S
    cross = np.abs(vs[:, 0] * acc[:, 1] - vs[:, 1] * acc[:, 0])
    return cross[keep] / speed[keep] ** 3


# ----------------------------------------------------------------------------- summary


def _percentile(values: Sequence[float], q: float) -> float | None:
    arr = np.asarray(values, dtype=float)
    return None if arr.size == 0 else float(np.percentile(arr, q))


def _replan_figures(stats: Mapping[str, Any] | None) -> dict[str, Any]:
    if stats is None:
        return {"replans": None, "infeasible_replans": None, "replan_ms_p50": None,
                "replan_ms_p99": None}  # fmt: skip
    out: dict[str, Any] = {
        "replans": None if stats.get("replans") is None else int(stats["replans"]),
        "infeasible_replans": None
        if stats.get("infeasible_replans") is None
        else int(stats["infeasible_replans"]),
    }
    if stats.get("replan_ms") is not None:
        out["replan_ms_p50"] = _percentile(stats["replan_ms"], 50)
        out["replan_ms_p99"] = _percentile(stats["replan_ms"], 99)
        if out["replans"] is None:
            out["replans"] = len(stats["replan_ms"])
    else:
        for k in ("replan_ms_p50", "replan_ms_p99"):
            out[k] = None if stats.get(k) is None else float(stats[k])
    return out


def replan_stats_from_records(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """``replan_stats`` from planner-log records (see the module docstring)."""
    ms = []
    infeasible = 0
    for r in records:
        lat = r.get("latency_ms")
        if "event" in r or isinstance(lat, bool) or not isinstance(lat, int | float):
            continue
        ms.append(float(lat))
        if r.get("feasible") is False:
            infeasible += 1
    return {"replans": len(ms), "infeasible_replans": infeasible, "replan_ms": ms}


def score(
    truth_log: TruthLog | str | Path,
    *,
    replan_stats: Mapping[str, Any] | None = None,
    planner_records: Sequence[Mapping[str, Any]] | None = None,
    wall_seconds: float | None = None,
) -> dict[str, Any]:
    """The summary dict for a flight (see the module docstring for every definition).

    Give at most one of ``replan_stats`` and ``planner_records``.
    """
    if replan_stats is not None and planner_records is not None:
        raise ValueError("score: give replan_stats or planner_records, not both")
    if planner_records is not None:
        replan_stats = replan_stats_from_records(planner_records)
    log = truth_log if isinstance(truth_log, TruthLog) else read_truth_log(truth_log)
    h = log.header
    safe_r = float(h.get("safe_radius_m", 50.0))
    band = float(h.get("separation_band_m", 30.0))
    own_ne = log.own_ned[:, :2]
    own_down = log.own_ned[:, 2]
    finite = np.all(np.isfinite(log.own_ned), axis=1)
    if not finite.all():  # a corrupt sample must not poison every figure
        bad = int((~finite).sum())
        raise ValueError(f"{log.path}: ownship position is not finite in {bad} samples")

    losses = 0
    min_sep: float | None = None
    for icao in sorted(log.intruders):
        n_ep, best = separation_episodes(own_ne, log.intruders[icao], own_down, safe_r, band)
        losses += n_ep
        if best is not None and (min_sep is None or best < min_sep):
            min_sep = best

    zones = _zones_from_header(h)
    incursions = sum(zone_episodes(own_ne, z) for z in zones)
    clearance = None
    if zones and len(own_ne):
        clearance = float(np.min(ZoneSet(tuple(zones)).signed_distance(own_ne)))

    wps = h.get("waypoints") or []
    first = int(h.get("first_scored_waypoint", 1))
    scored = wps[first:]
    wp_ne = np.array([[w["north_m"], w["east_m"]] for w in scored], dtype=float).reshape(-1, 2)
    radii = np.array(
        [w.get("acceptance_radius_m") or DEFAULT_ACCEPTANCE_RADIUS_M for w in scored], dtype=float
    )
    reached_t = waypoints_reached(log.t_s, own_ne, wp_ne, radii)

    # the mission window: from the start until the last waypoint is reached (all of the log
    # when the mission is not complete); what the autopilot flies after the hand-back (its
    # own loiter) is not the path the companion flew
    complete = len(reached_t) == len(scored)
    t_end = reached_t[-1] if complete and reached_t else np.inf
    window = log.t_s <= t_end
    kappa = flown_curvature(log.t_s[window], log.own_vel[window, :2], own_ne[window])
    seg = np.diff(own_ne[window], axis=0)
    length = float(np.sum(np.hypot(seg[:, 0], seg[:, 1]))) if len(seg) else 0.0
    sim_s = float(log.t_s[-1] - log.t_s[0]) if len(log) >= 2 else 0.0

    summary: dict[str, Any] = {
        "scenario": log.scenario,
        "mission_complete": complete,
        "waypoints_reached": len(reached_t),
        "waypoints_total": len(scored),
        "min_separation_m": min_sep,
        "safe_radius_m": safe_r,
        "losses_of_separation": losses,
        "nfz_incursions": incursions,
        "max_flown_curvature_per_m": float(kappa.max()) if kappa.size else 0.0,
        "flown_length_m": length,
        **_replan_figures(replan_stats),
        "sim_seconds": sim_s,
        "wall_seconds": None if wall_seconds is None else float(wall_seconds),
        # diagnostics beyond the DESIGN.md keys
        "separation_band_m": band,
        "min_nfz_clearance_m": clearance,
        "waypoint_reached_s": reached_t,
        "truth_samples": len(log),
        "truncated_lines": log.truncated_lines,
    }
    return summary


def summary_ok(summary: Mapping[str, Any]) -> bool:
    """The demo's success rule: mission complete, no loss of separation, no incursion."""
    return (
        bool(summary["mission_complete"])
        and summary["losses_of_separation"] == 0
        and summary["nfz_incursions"] == 0
    )
