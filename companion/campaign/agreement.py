"""How often two sims agree on the same encounters: ``swerve campaign report DIR --against OTHER``.

Input: the rows of two campaigns flown on the same encounters (the same model and seed, or the
same scenario files) — typically ``--sim sitl`` in DIR and ``--sim kinematic`` in OTHER — and
the arms to compare. Pairs are matched on (encounter, arm); rows with an error on either side
are left out and counted. Output (:func:`compare`), per arm:

- the 2×2 table of "lost separation" (≥ 1 LoS) in DIR vs OTHER, the agreement rate (both or
  neither) and the disagreements each way;
- the same for mission completion and for zone incursions;
- the closest-approach difference DIR − OTHER over the pairs where both had traffic in the
  band: median, median absolute and 95th-percentile absolute, in metres;
- the disagreeing encounters (LoS or completion differ), worst first, with both closest
  approaches: the ones to replay and explain.

Pure: rows in, a JSON-able dict out (:func:`markdown` renders it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["compare", "markdown"]


def _lost(row: dict) -> bool:
    return (row.get("losses_of_separation") or 0) > 0


def _table(pairs: list[tuple[dict, dict]], flag) -> dict:
    both = sum(1 for a, b in pairs if flag(a) and flag(b))
    only_a = sum(1 for a, b in pairs if flag(a) and not flag(b))
    only_b = sum(1 for a, b in pairs if not flag(a) and flag(b))
    n = len(pairs)
    neither = n - both - only_a - only_b
    return {
        "both": both,
        "only_this": only_a,
        "only_other": only_b,
        "neither": neither,
        "agreement": (both + neither) / n if n else None,
    }


def compare(rows: Sequence[dict], other: Sequence[dict], arms: Sequence[str]) -> dict:
    """Per arm, how the rows of this campaign agree with ``other``'s on the same encounters."""
    mine = {(r["encounter"], r["arm"]): r for r in rows}
    theirs = {(r["encounter"], r["arm"]): r for r in other}
    out: dict = {}
    for arm in arms:
        keys = sorted(k for k in mine if k[1] == arm and k in theirs)
        errors = [k for k in keys if mine[k].get("error") or theirs[k].get("error")]
        pairs = [(mine[k], theirs[k]) for k in keys if k not in errors]
        if not keys:
            continue
        diffs = np.array(
            [
                a["min_separation_m"] - b["min_separation_m"]
                for a, b in pairs
                if a.get("min_separation_m") is not None and b.get("min_separation_m") is not None
            ],
            dtype=float,
        )
        disagree = [
            (a, b)
            for a, b in pairs
            if _lost(a) != _lost(b) or bool(a["mission_complete"]) != bool(b["mission_complete"])
        ]
        disagree.sort(
            key=lambda ab: min(
                ab[0].get("min_separation_m") or np.inf, ab[1].get("min_separation_m") or np.inf
            )
        )
        out[arm] = {
            "pairs": len(pairs),
            "errors": len(errors),
            "los": _table(pairs, _lost),
            "completed": _table(pairs, lambda r: bool(r["mission_complete"])),
            "incursion": _table(pairs, lambda r: (r.get("nfz_incursions") or 0) > 0),
            "min_sep_diff_m": {
                "n": int(diffs.size),
                "median": float(np.median(diffs)) if diffs.size else None,
                "median_abs": float(np.median(np.abs(diffs))) if diffs.size else None,
                "p95_abs": float(np.percentile(np.abs(diffs), 95)) if diffs.size else None,
            },
            "disagreements": [
                {
                    "encounter": a["encounter"],
                    "class": a.get("class"),
                    "intruders": a.get("intruders"),
                    "this": {
                        "sim": a.get("sim"),
                        "min_separation_m": a.get("min_separation_m"),
                        "los": a.get("losses_of_separation"),
                        "completed": a["mission_complete"],
                    },
                    "other": {
                        "sim": b.get("sim"),
                        "min_separation_m": b.get("min_separation_m"),
                        "los": b.get("losses_of_separation"),
                        "completed": b["mission_complete"],
                    },
                }
                for a, b in disagree
            ],
        }
    return out


def _m(x) -> str:
    return "n/a" if x is None else f"{x:.1f}"


def markdown(result: dict, this: str, other: str) -> list[str]:
    """``report.md``'s section for :func:`compare`'s result."""
    md = [f"## Agreement with `{other}`", ""]
    if not result:
        return md + ["No (encounter, arm) pair was flown in both.", ""]
    md += [
        f"Pairs matched on (encounter, arm): this campaign ({this}) vs `{other}`.",
        "",
        "| arm | pairs | LoS both | LoS only here | LoS only there | LoS agreement | "
        "completed agreement | incursion agreement | closest-approach diff median / "
        "median abs / p95 abs (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for arm, r in result.items():
        d = r["min_sep_diff_m"]
        md.append(
            f"| {arm} | {r['pairs']} | {r['los']['both']} | {r['los']['only_this']} | "
            f"{r['los']['only_other']} | {100 * (r['los']['agreement'] or 0):.1f} % | "
            f"{100 * (r['completed']['agreement'] or 0):.1f} % | "
            f"{100 * (r['incursion']['agreement'] or 0):.1f} % | "
            f"{_m(d['median'])} / {_m(d['median_abs'])} / {_m(d['p95_abs'])} |"
        )
    for arm, r in result.items():
        if not r["disagreements"]:
            continue
        md += ["", f"Disagreements of `{arm}` (LoS or completion differ):", ""]
        md += [
            "| encounter | class | intruders | closest here (m) | LoS here | completed here | "
            "closest there (m) | LoS there | completed there |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for e in r["disagreements"][:20]:
            a, b = e["this"], e["other"]
            md.append(
                f"| {e['encounter']} | {e['class']} | {e['intruders']} | "
                f"{_m(a['min_separation_m'])} | {a['los']} | {a['completed']} | "
                f"{_m(b['min_separation_m'])} | {b['los']} | {b['completed']} |"
            )
    return md + [""]
