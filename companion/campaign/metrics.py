"""Campaign metrics, one definition: rates with confidence intervals from result rows.

Input: rows (``rows.jsonl``, :mod:`companion.campaign.rows`; every outcome field there is
``mission.scoring.score``'s, computed from the flight's truth). Output: per (class, arm) a
dict of the figures below. Pure: the bootstrap draws from ``numpy.random.default_rng(seed)``.
Rows with an ``error`` are left out (and counted, ``errors``).

Definitions, per arm over its encounters (n):

- **LoS rate**: encounters with ``losses_of_separation >= 1``, / n; 95 % **Wilson score**
  interval (good coverage at small rates, never outside [0, 1]).
- **NMAC-like rate**: encounters with ``min_separation_m < nmac_radius_m`` (default 15 m),
  / n; Wilson interval.
- **Risk ratio** vs ``baseline`` (``unmitigated``), paired by encounter over the encounters
  both arms flew: (LoS encounters of the arm) / (LoS encounters of the baseline); 95 %
  **percentile bootstrap** interval over encounters resampled with replacement (``n_boot``
  resamples, seeded); a resample in which the baseline has no LoS counts as an infinite ratio
  (conservative). ``None`` when the baseline has no LoS at all.
- **Zone incursion rate**: encounters with ``nfz_incursions >= 1``; **completion rate**:
  ``mission_complete``; both with Wilson intervals.
- **Extra flown length** vs the baseline, paired, over the encounters both completed:
  100 x (flown_length / baseline flown_length - 1) %, median and 95th percentile.
- **Replan latency**: the median of the rows' ``replan_ms_p50`` and the 99th percentile of
  their ``replan_ms_p99`` (wall time; ``None`` without replans).
- **Nuisance rate**: among the encounters the baseline flight cleared by more than
  ``well_clear_m`` (its ``min_separation_m`` > well_clear_m, or no intruder ever in the band),
  those in which the arm's ``max_deviation_m`` exceeded the baseline's own by more than
  ``deviation_m``; Wilson interval. (Both are measured from the nominal fly-by path, which
  the baseline itself does not fly: its legs pass through each waypoint on the leg's yaw, and
  on a seed-4 prefix 74 % of the cleared encounters had the `unmitigated` flight more than
  50 m off the fly-by corners. Against the nominal path alone every arm's nuisance rate was
  that baseline's.)

Classes: ``all``, then each encounter class present (``standard``, ``dense``, ``clear``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["MetricsConfig", "wilson_interval", "bootstrap_risk_ratio", "arm_metrics", "summarise"]

Z95 = 1.959963984540054


@dataclass(frozen=True)
class MetricsConfig:
    baseline: str = "unmitigated"
    nmac_radius_m: float = 15.0
    well_clear_m: float = 100.0
    deviation_m: float = 50.0
    n_boot: int = 2000
    seed: int = 0


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of k successes in n trials ((0, 1) when n == 0)."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    den = 1.0 + z * z / n
    ctr = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, ctr - half), min(1.0, ctr + half))


def _rate(flags: Sequence[bool]) -> dict:
    k, n = int(sum(bool(f) for f in flags)), len(flags)
    lo, hi = wilson_interval(k, n)
    return {"k": k, "n": n, "rate": (k / n) if n else None, "lo": lo, "hi": hi}


def inf_if_nan(x: float) -> float:
    """``x``, or +inf where it is NaN (only inf - inf makes a NaN among the ratios)."""
    return math.inf if math.isnan(x) else float(x)


def bootstrap_risk_ratio(
    arm_los: Sequence[bool], base_los: Sequence[bool], n_boot: int, seed: int
) -> dict:
    """Paired risk ratio with its percentile bootstrap 95 % interval (see module docstring)."""
    a = np.asarray(arm_los, dtype=float)
    b = np.asarray(base_los, dtype=float)
    n = len(a)
    if n == 0 or b.sum() == 0:
        return {"ratio": None, "lo": None, "hi": None, "n": n}
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(n_boot, n))
    num, den = a[idx].sum(axis=1), b[idx].sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf)
        # a percentile between two infinite ratios is inf (numpy's interpolation gives NaN)
        lo, hi = (inf_if_nan(x) for x in np.percentile(ratios, [2.5, 97.5]))
    return {"ratio": float(a.sum() / b.sum()), "lo": float(lo), "hi": float(hi), "n": n}


def _ok(rows: Iterable[dict]) -> list[dict]:
    return [r for r in rows if not r.get("error")]


def arm_metrics(rows: Sequence[dict], base: Sequence[dict], cfg: MetricsConfig) -> dict:
    """The figures of one arm's rows, paired with the baseline's rows ``base`` (any order)."""
    rows = _ok(rows)
    by_enc = {r["encounter"]: r for r in _ok(base)}
    sep = [r.get("min_separation_m") for r in rows]
    out = {
        "encounters": len(rows),
        "los": _rate([(r.get("losses_of_separation") or 0) >= 1 for r in rows]),
        "nmac": _rate([s is not None and s < cfg.nmac_radius_m for s in sep]),
        "nfz": _rate([(r.get("nfz_incursions") or 0) >= 1 for r in rows]),
        "complete": _rate([bool(r.get("mission_complete")) for r in rows]),
    }
    paired = [(r, by_enc[r["encounter"]]) for r in rows if r["encounter"] in by_enc]
    out["risk_ratio"] = bootstrap_risk_ratio(
        [(r.get("losses_of_separation") or 0) >= 1 for r, _ in paired],
        [(b.get("losses_of_separation") or 0) >= 1 for _, b in paired],
        cfg.n_boot,
        cfg.seed,
    )
    extra = [
        100.0 * (r["flown_length_m"] / b["flown_length_m"] - 1.0)
        for r, b in paired
        if r.get("mission_complete") and b.get("mission_complete") and b.get("flown_length_m")
    ]
    out["extra_length_pct"] = {
        "n": len(extra),
        "median": float(np.median(extra)) if extra else None,
        "p95": float(np.percentile(extra, 95)) if extra else None,
    }
    p50 = [r["replan_ms_p50"] for r in rows if r.get("replan_ms_p50") is not None]
    p99 = [r["replan_ms_p99"] for r in rows if r.get("replan_ms_p99") is not None]
    out["replan_ms"] = {
        "p50": float(np.median(p50)) if p50 else None,
        "p99": float(np.percentile(p99, 99)) if p99 else None,
    }
    cleared = [
        (r, b)
        for r, b in paired
        if b.get("min_separation_m") is None or b["min_separation_m"] > cfg.well_clear_m
    ]
    out["nuisance"] = _rate(
        [
            (r.get("max_deviation_m") or 0.0) - (b.get("max_deviation_m") or 0.0) > cfg.deviation_m
            for r, b in cleared
        ]
    )
    return out


def summarise(
    rows: Sequence[dict], arms: Sequence[str] | None = None, cfg: MetricsConfig | None = None
) -> list[dict]:
    """Per (class, arm): ``{"class", "arm", "errors", **arm_metrics}``; classes ``all`` first."""
    cfg = cfg or MetricsConfig()
    arms = list(arms) if arms is not None else sorted({r["arm"] for r in rows})
    classes = ["all"] + [
        c for c in ("standard", "dense", "clear") if any(r.get("class") == c for r in rows)
    ]
    out = []
    for cls in classes:
        sel = [r for r in rows if cls == "all" or r.get("class") == cls]
        base = [r for r in sel if r["arm"] == cfg.baseline]
        for arm in arms:
            mine = [r for r in sel if r["arm"] == arm]
            if not mine:
                continue
            m = arm_metrics(mine, base, cfg)
            out.append(
                {"class": cls, "arm": arm, "errors": sum(1 for r in mine if r.get("error")), **m}
            )
    return out
