"""Campaign encounters: encounter *i* of seed *s* drawn from an :class:`EncounterModel`.

Input: a validated model (:mod:`mission.encounter_model`), a seed and an index. Output: an
:class:`Encounter` — an ordinary scenario-v1 mapping (``mission.scenario.parse_scenario``
accepts it; :meth:`Encounter.yaml` is the file ``swerve demo FILE`` replays) and its
descriptors. Pure: every draw comes from ``numpy.random.default_rng([seed, index])``, so an
encounter is a function of (model, seed, index) alone, whatever else a campaign draws.

Construction (all horizontal geometry in the scenario's local NED frame):

1. The mission starts at (0, 0) on a uniform heading; each further leg turns left or right by
   ``turn_deg``. The **nominal path** is :func:`mission.nominal.fillet_path` of the waypoints at
   the minimum turn radius, flown at airspeed: what the aircraft flies with no avoidance.
2. The class: dense (``dense.probability``, ``dense.count`` intruders), clear
   (``clear.probability``: the miss distances come from ``clear.miss_distance_m``) or standard.
3. Each intruder gets a closest-approach time t_c uniform along the nominal flight, a course
   (ownship course at t_c + ``approach_deg``), a speed, a miss distance m and a side. Its
   position at t_c is the ownship's nominal position plus m along the normal to the relative
   velocity, so the straight-line relative motion has its closest approach m at t_c: flown
   unmitigated, the pass is at most m (< R_safe) horizontally, at a constant vertical offset
   inside the separation band. It appears ``lead_time_s`` before t_c (at 0 at the earliest) and
   flies at constant velocity.
4. Zones (``zones.probability``): circles or rectangles beside the nominal path, their edge
   ``clearance_m`` from it and at least ``waypoint_clearance_m`` from every waypoint (which
   keeps them off the turn circles), so the nominal path stays feasible. A zone whose draw
   breaks a clearance is redrawn, up to 20 times, then left out.
5. Sensing, wind, duration as the model says.

:func:`nominal_miss_m` recomputes each intruder's unmitigated miss on the nominal path (the
check of step 3); :func:`max_deviation_m` is the one definition of a flown track's distance
from the nominal path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from mission.encounter_model import EncounterModel, Range
from mission.nominal import fillet_path
from mission.zones import CircleZone, PolygonZone, ZoneSet

__all__ = [
    "CLASSES",
    "DENSE_MIN_INTRUDERS",
    "Encounter",
    "encounter_class",
    "encounter_id",
    "draw_encounter",
    "nominal_miss_m",
    "max_deviation_m",
    "scenario_class",
]

CLASSES = ("standard", "dense", "clear")
#: a scenario not drawn from a model is in the dense class from this many intruders
DENSE_MIN_INTRUDERS = 10
_ICAO_BASE = 0xE00000
_ZONE_TRIES = 20
_SPEED_TRIES = 50
#: the nominal path as a polyline of this step (m)
PATH_STEP_M = 5.0


@dataclass(frozen=True)
class Encounter:
    """One drawn encounter: ``scenario`` is a scenario-v1 mapping; the rest describes it."""

    id: str
    seed: int
    index: int
    cls: str
    scenario: dict
    nominal_miss_m: tuple[float, ...]  # per intruder, unmitigated, on the nominal path
    nominal_length_m: float

    @property
    def descriptors(self) -> dict[str, Any]:
        """What a campaign row records about the encounter (JSON-able)."""
        s = self.scenario
        imperfect = any(
            s["sensing"].get(k, 0) > 0
            for k in ("position_noise_m", "velocity_noise_m_s", "latency_s", "dropout_prob")
        )
        return {
            "class": self.cls,
            "intruders": len(s["traffic"]),
            "legs": len(s["mission"]) - 1,
            "zones": len(s["no_fly_zones"]),
            "imperfect_sensing": imperfect,
            "wind_m_s": math.hypot(s["wind"]["north_m_s"], s["wind"]["east_m_s"]),
            "nominal_miss_m": min(self.nominal_miss_m) if self.nominal_miss_m else None,
            "nominal_length_m": self.nominal_length_m,
        }

    def yaml(self) -> str:
        """The scenario file text (floats written exactly, so it reloads bit for bit)."""
        head = (
            f"# encounter {self.index} of seed {self.seed}, class {self.cls}; "
            f"replay: swerve demo <this file>\n"
        )
        return head + yaml.safe_dump(self.scenario, sort_keys=False, width=100)


def encounter_id(model_name: str, seed: int, index: int) -> str:
    return f"{model_name}-s{seed}-{index:06d}"


def _u(rng: np.random.Generator, r: Range) -> float:
    return float(r.lo) if r.lo == r.hi else float(rng.uniform(r.lo, r.hi))


def _ui(rng: np.random.Generator, lohi: tuple[int, int]) -> int:
    return int(rng.integers(lohi[0], lohi[1] + 1))


class _Path:
    """The nominal path as a polyline with arc length; position and course at a time."""

    def __init__(self, waypoints: np.ndarray, turn_radius_m: float, speed_m_s: float) -> None:
        self.pts = fillet_path(waypoints, turn_radius_m, step_m=PATH_STEP_M)
        seg = np.diff(self.pts, axis=0)
        self.s = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        self.length_m = float(self.s[-1])
        self.speed = speed_m_s

    def at(self, t_s: float) -> tuple[np.ndarray, float]:
        d = min(max(t_s * self.speed, 0.0), self.length_m)
        p = np.array([np.interp(d, self.s, self.pts[:, 0]), np.interp(d, self.s, self.pts[:, 1])])
        k = int(np.clip(np.searchsorted(self.s, d, side="right") - 1, 0, len(self.pts) - 2))
        dn, de = self.pts[k + 1] - self.pts[k]
        return p, math.atan2(de, dn)


def _mission(rng: np.random.Generator, m: EncounterModel) -> np.ndarray:
    heading = float(rng.uniform(-math.pi, math.pi))
    pts = [np.zeros(2)]
    for leg in range(_ui(rng, m.legs)):
        if leg:
            turn = math.radians(_u(rng, m.turn_deg)) * (1.0 if rng.random() < 0.5 else -1.0)
            heading += turn
        length = _u(rng, m.leg_length_m)
        pts.append(pts[-1] + length * np.array([math.cos(heading), math.sin(heading)]))
    return np.array(pts)


def _intruder(rng, m: EncounterModel, path: _Path, miss_range: Range, k: int) -> dict:
    t_end = path.length_m / path.speed - m.cpa_end_margin_s
    t_c = float(rng.uniform(m.cpa_start_s, t_end)) if t_end > m.cpa_start_s else t_end / 2
    own_p, own_c = path.at(t_c)
    v_own = path.speed * np.array([math.cos(own_c), math.sin(own_c)])
    for _ in range(_SPEED_TRIES):
        course = own_c + math.radians(_u(rng, m.approach_deg))
        v = _u(rng, m.speed_m_s) * np.array([math.cos(course), math.sin(course)])
        rel = v - v_own
        if np.hypot(*rel) >= max(m.min_relative_speed_m_s, 1e-6):
            break
    else:  # the model allows only near-formation flight: take the last draw as it is
        rel = v - v_own if np.hypot(*(v - v_own)) > 0 else np.array([1.0, 0.0])
    normal = np.array([-rel[1], rel[0]]) / np.hypot(*rel)
    miss = _u(rng, miss_range) * (1.0 if rng.random() < 0.5 else -1.0)
    at_cpa = own_p + miss * normal
    appear = max(0.0, t_c - _u(rng, m.lead_time_s))
    start = at_cpa - v * (t_c - appear)
    return {
        "icao": _ICAO_BASE + k,
        "callsign": f"ENC{k + 1:02d}",
        "appear_s": appear,
        "start": {
            "north_m": float(start[0]),
            "east_m": float(start[1]),
            "alt_m": m.altitude_m + _u(rng, m.vertical_offset_m),
        },
        "velocity": {"north_m_s": float(v[0]), "east_m_s": float(v[1]), "up_m_s": 0.0},
    }


def _zone(rng, m: EncounterModel, path: _Path, waypoints: np.ndarray) -> dict | None:
    for _ in range(_ZONE_TRIES):
        d = float(rng.uniform(0.1, 0.9)) * path.length_m
        p, c = path.at(d / path.speed)
        side = 1.0 if rng.random() < 0.5 else -1.0
        normal = side * np.array([-math.sin(c), math.cos(c)])
        size = _u(rng, m.zone_radius_m)
        clearance = _u(rng, m.zone_clearance_m)
        if rng.random() < m.polygon_probability:
            half_w = size * float(rng.uniform(0.5, 1.0))  # across-path half size
            ctr = p + normal * (clearance + half_w)
            rot = c + float(rng.uniform(-0.3, 0.3))
            ax = np.array([math.cos(rot), math.sin(rot)])
            ay = np.array([-ax[1], ax[0]])
            corners = [
                ctr + sx * size * ax + sy * half_w * ay
                for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
            spec = {"polygon": [[float(q[0]), float(q[1])] for q in corners]}
            zone = PolygonZone(tuple((float(q[0]), float(q[1])) for q in corners))
        else:
            ctr = p + normal * (clearance + size)
            spec = {"circle": {"north_m": float(ctr[0]), "east_m": float(ctr[1]), "radius_m": size}}
            zone = CircleZone(float(ctr[0]), float(ctr[1]), size)
        if (
            float(np.min(zone.clearance_m(path.pts))) >= 0.95 * m.zone_clearance_m.lo
            and float(np.min(zone.clearance_m(waypoints))) >= m.waypoint_clearance_m
        ):
            return spec
    return None


def _class_of(u: float, model: EncounterModel) -> str:
    """The class a uniform draw ``u`` in [0, 1) picks (dense, clear, else standard)."""
    if u < model.dense_probability:
        return "dense"
    if u < model.dense_probability + model.clear_probability:
        return "clear"
    return "standard"


def encounter_class(model: EncounterModel, seed: int, index: int) -> str:
    """The class of encounter ``index`` of ``seed``, as :func:`draw_encounter` draws it,
    without drawing its traffic, zones and sensing (the mission and one number)."""
    if seed < 0 or index < 0:
        raise ValueError(f"seed and index must be >= 0, got {seed}, {index}")
    rng = np.random.default_rng([seed, index])
    _mission(rng, model)
    return _class_of(rng.random(), model)


def draw_encounter(model: EncounterModel, seed: int, index: int) -> Encounter:
    """Encounter ``index`` of ``seed`` (see the module docstring for the construction)."""
    if seed < 0 or index < 0:
        raise ValueError(f"seed and index must be >= 0, got {seed}, {index}")
    rng = np.random.default_rng([seed, index])
    ac = model.aircraft
    wps = _mission(rng, model)
    path = _Path(wps, ac.min_turn_radius_m, ac.airspeed_m_s)
    cls = _class_of(rng.random(), model)
    if cls == "dense":
        n, miss_range = _ui(rng, model.dense_count), model.miss_distance_m
    elif cls == "clear":
        n, miss_range = _ui(rng, model.count), model.clear_miss_distance_m
    else:
        n, miss_range = _ui(rng, model.count), model.miss_distance_m
    traffic = [_intruder(rng, model, path, miss_range, k) for k in range(n)]
    zones = []
    if rng.random() < model.zone_probability:
        for _ in range(_ui(rng, model.zone_count)):
            z = _zone(rng, model, path, wps)
            if z is not None:
                zones.append(z)
    sensing: dict[str, Any] = {
        "range_m": _u(rng, model.sensing_range_m),
        "adsb_rate_hz": _u(rng, model.adsb_rate_hz),
    }
    if rng.random() < model.imperfect_probability:
        sensing.update(
            position_noise_m=_u(rng, model.position_noise_m),
            velocity_noise_m_s=_u(rng, model.velocity_noise_m_s),
            latency_s=_u(rng, model.latency_s),
            dropout_prob=_u(rng, model.dropout_prob),
            seed=int(rng.integers(0, 2**31)),
        )
    wind = {"north_m_s": 0.0, "east_m_s": 0.0}
    if rng.random() < model.wind_probability:
        speed, to = _u(rng, model.wind_speed_m_s), float(rng.uniform(-math.pi, math.pi))
        wind = {"north_m_s": speed * math.cos(to), "east_m_s": speed * math.sin(to)}
    t_nom = path.length_m / ac.airspeed_m_s
    first_yaw = math.degrees(math.atan2(wps[1, 1] - wps[0, 1], wps[1, 0] - wps[0, 0]))
    eid = encounter_id(model.name, seed, index)
    scenario = {
        "version": 1,
        "name": eid,
        "description": (
            f"Encounter {index} of seed {seed} drawn from encounter model {model.name!r} "
            f"(version {model.version}): class {cls}, {n} intruders, {len(wps) - 1} legs."
        ),
        "origin": {
            "lat_deg": model.origin.lat_deg,
            "lon_deg": model.origin.lon_deg,
            "alt_amsl_m": model.origin.alt_amsl_m,
        },
        "aircraft": {
            "model": ac.model,
            "airspeed_m_s": ac.airspeed_m_s,
            "min_turn_radius_m": ac.min_turn_radius_m,
            "safe_radius_m": ac.safe_radius_m,
        },
        "altitude_m": model.altitude_m,
        "mission": [
            {
                "north_m": float(w[0]),
                "east_m": float(w[1]),
                "yaw_deg": first_yaw if i == 0 else None,
            }
            for i, w in enumerate(wps)
        ],
        "no_fly_zones": zones,
        "traffic": traffic,
        "sensing": sensing,
        "wind": wind,
        "duration_s": round(model.duration_factor * t_nom + model.duration_margin_s, 1),
        "separation_band_m": model.separation_band_m,
    }
    from mission.scenario import parse_scenario

    parsed = parse_scenario(scenario, f"{eid}.yaml")
    return Encounter(eid, seed, index, cls, scenario, nominal_miss_m(parsed), path.length_m)


def nominal_miss_m(scenario: Any, dt_s: float = 0.05) -> tuple[float, ...]:
    """Per intruder of a parsed scenario: its smallest horizontal distance to the ownship flying
    the nominal path at airspeed, over the times both are present and the vertical offset is
    inside the separation band (inf when never); sampled every ``dt_s`` plus the exact
    closest approach between samples (both move linearly between them)."""
    ac = scenario.aircraft
    path = _Path(scenario.waypoints_ne(), ac.min_turn_radius_m, ac.airspeed_m_s)
    t = np.arange(0.0, path.length_m / path.speed + dt_s, dt_s)
    own = np.column_stack(
        [
            np.interp(np.minimum(t * path.speed, path.length_m), path.s, path.pts[:, i])
            for i in range(2)
        ]
    )
    band = scenario.separation_band_m
    out = []
    for spec in scenario.traffic:
        pos = np.full((len(t), 3), np.nan)
        if not spec.track:
            live = t >= spec.appear_s
            if spec.disappear_s is not None:
                live &= t < spec.disappear_s
            p0, v = np.asarray(spec.start_ned_m), np.asarray(spec.velocity_ned_m_s)
            pos[live] = p0 + np.outer(t[live] - spec.appear_s, v)
        else:
            for k, tk in enumerate(t):
                st = spec.state_at(float(tk))
                if st is not None:
                    pos[k] = st[0]
        ok = np.isfinite(pos[:, 0]) & (np.abs(-pos[:, 2] - scenario.altitude_m) < band)
        rel = pos[:, :2] - own
        d = np.where(ok, np.hypot(rel[:, 0], rel[:, 1]), np.inf)
        best = float(np.min(d)) if len(d) else math.inf
        pair = ok[:-1] & ok[1:]
        if pair.any():  # the exact closest approach between consecutive in-band samples
            r0, dr = rel[:-1][pair], np.diff(rel, axis=0)[pair]
            den = np.einsum("ij,ij->i", dr, dr)
            s = np.clip(-np.einsum("ij,ij->i", r0, dr) / np.maximum(den, 1e-12), 0.0, 1.0)
            best = min(best, float(np.min(np.hypot(*(r0 + s[:, None] * dr).T))))
        out.append(best)
    return tuple(out)


def max_deviation_m(
    own_ne: np.ndarray, scenario: Any, until_s: float | None = None, t_s: np.ndarray | None = None
) -> float:
    """Largest horizontal distance (m) of a flown track (T, 2) from the scenario's nominal path
    (the fillet polyline in PATH_STEP_M steps: within 3 cm of the arcs at a 100 m radius);
    with ``t_s`` (T,) and ``until_s``, only the samples up to ``until_s`` count (e.g. the time
    the last waypoint was reached)."""
    own = np.asarray(own_ne, dtype=float).reshape(-1, 2)
    if t_s is not None and until_s is not None:
        own = own[np.asarray(t_s) <= until_s]
    if len(own) == 0:
        return 0.0
    ac = scenario.aircraft
    pts = fillet_path(scenario.waypoints_ne(), ac.min_turn_radius_m, step_m=PATH_STEP_M)
    a, b = pts[:-1], pts[1:]
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    worst = 0.0
    for chunk in np.array_split(own, max(1, len(own) // 512)):
        ap = chunk[:, None, :] - a[None, :, :]
        s = np.clip(np.einsum("nij,ij->ni", ap, ab) / den, 0.0, 1.0)
        d = np.hypot(*(ap - s[..., None] * ab[None]).transpose(2, 0, 1))
        worst = max(worst, float(np.max(np.min(d, axis=1))))
    return worst


def scenario_class(n_intruders: int) -> str:
    """The class of a scenario not drawn from a model: dense from DENSE_MIN_INTRUDERS on."""
    return "dense" if n_intruders >= DENSE_MIN_INTRUDERS else "standard"


def zones_of(scenario: Any) -> ZoneSet:
    return ZoneSet(tuple(scenario.no_fly_zones))
