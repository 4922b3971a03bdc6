"""``swerve campaign report DIR``: ``report.md``, ``report.png`` and ``metrics.json`` from rows.

Input: a campaign directory (``campaign.json``, ``rows.jsonl``) and a
:class:`~companion.campaign.metrics.MetricsConfig`. Output files:

- ``report.md``: what was run; per (class, arm) the table of :func:`metrics.summarise` with the
  95 % intervals; the ten worst encounters of the focus arm (``swerve`` when flown, else the
  first arm) — most losses of separation, then smallest closest approach — each with its
  closest approach in every arm and the exact ``swerve demo`` command that replays it in the
  SITL;
- ``report.png``: the LoS rate per arm with its interval, the distribution (empirical CDF) of
  the closest approach per arm, and the closest approach of each encounter unmitigated vs
  mitigated (the designed nominal miss when no ``unmitigated`` arm was flown);
- ``metrics.json``: the table as numbers;
- with ``against`` (``--against OTHER``): how this campaign's outcomes agree, encounter by
  encounter, with another campaign's on the same encounters (the SITL vs the kinematic loop).
Stateless apart from the files it writes.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

from companion.campaign.agreement import compare, markdown
from companion.campaign.metrics import MetricsConfig, summarise
from companion.campaign.rows import RowFile

__all__ = ["write_report", "replay_command"]


def replay_command(out_dir: Path, row: dict) -> str:
    """The command that flies a row's encounter with its arm in the SITL."""
    f = Path(row["scenario_file"])
    f = f if f.is_absolute() else Path(out_dir) / f
    cmd = ["swerve", "demo", str(f), "--out", str(Path(out_dir) / "replay" / row["encounter"])]
    if row["arm"] == "no-vo":
        cmd.append("--no-vo")
    return shlex.join(cmd)


def _pct(x: float | None, digits: int = 2) -> str:
    return "n/a" if x is None else f"{100 * x:.{digits}f} %"


def _rate(r: dict) -> str:
    if not r["n"]:
        return "n/a"
    return f"{r['k']}/{r['n']} = {_pct(r['rate'])} [{_pct(r['lo'])}, {_pct(r['hi'])}]"


def _num(x: float | None, fmt: str = ".2f") -> str:
    return "n/a" if x is None else format(x, fmt)


def _rr(r: dict) -> str:
    if r["ratio"] is None:
        return "n/a"
    return f"{r['ratio']:.3f} [{_num(r['lo'], '.3f')}, {_num(r['hi'], '.3f')}]"


def _table(summary: list[dict], cfg: MetricsConfig) -> list[str]:
    lines = [
        f"| class | arm | n | LoS rate [95 % CI] | NMAC-like (< {cfg.nmac_radius_m:g} m) | "
        f"risk ratio vs {cfg.baseline} [95 % CI] | zone incursions | mission complete | "
        "extra length median / p95 | replan p50 / p99 ms | nuisance |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        ex, rp = s["extra_length_pct"], s["replan_ms"]
        lines.append(
            f"| {s['class']} | {s['arm']} | {s['encounters']} | {_rate(s['los'])} | "
            f"{_rate(s['nmac'])} | {_rr(s['risk_ratio'])} | {_rate(s['nfz'])} | "
            f"{_rate(s['complete'])} | {_num(ex['median'], '.1f')} % / {_num(ex['p95'], '.1f')} % "
            f"| {_num(rp['p50'], '.1f')} / {_num(rp['p99'], '.1f')} | {_rate(s['nuisance'])} |"
        )
    return lines


def _worst(rows: list[dict], arm: str, n: int = 10) -> list[dict]:
    mine = [r for r in rows if r["arm"] == arm and not r.get("error")]
    inf = float("inf")

    def key(r):
        sep = r.get("min_separation_m")
        return (-(r.get("losses_of_separation") or 0), inf if sep is None else sep, r["encounter"])

    return sorted(mine, key=key)[:n]


def _plot(path: Path, rows: list[dict], summary: list[dict], arms: list[str], cfg, r_safe):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(1, 3, figsize=(16, 5))
    colour = {arm: f"C{i}" for i, arm in enumerate(arms)}  # one colour per arm in every panel
    alls = [s for s in summary if s["class"] == "all"]
    x = np.arange(len(alls))
    rate = np.array([100 * (s["los"]["rate"] or 0.0) for s in alls])
    lo = np.array([100 * s["los"]["lo"] for s in alls])
    hi = np.array([100 * s["los"]["hi"] for s in alls])
    ax[0].bar(x, rate, color="tab:blue", alpha=0.7)
    # the interval holds the estimate; a rounding step outside it (k == n: hi = 1 - 1e-16) is 0
    err = np.maximum([rate - lo, hi - rate], 0.0)
    ax[0].errorbar(x, rate, yerr=err, fmt="none", ecolor="k", capsize=4)
    ax[0].set_xticks(x, [s["arm"] for s in alls])
    ax[0].set_ylabel("encounters with a loss of separation (%)")
    ax[0].set_title("LoS rate per arm (95 % Wilson interval)")
    for arm in arms:
        sep = np.sort(
            [
                r["min_separation_m"]
                for r in rows
                if r["arm"] == arm and not r.get("error") and r.get("min_separation_m") is not None
            ]
        )
        if sep.size:
            ax[1].step(
                sep, np.arange(1, sep.size + 1) / sep.size, where="post", label=arm,
                color=colour[arm],
            )  # fmt: skip
    ax[1].axvline(r_safe, color="k", ls="--", lw=1, label=f"R_safe {r_safe:g} m")
    ax[1].axvline(
        cfg.nmac_radius_m, color="0.5", ls=":", lw=1, label=f"NMAC-like {cfg.nmac_radius_m:g} m"
    )
    ax[1].set_xscale("symlog", linthresh=10.0)
    ax[1].set_xlim(left=0.0)  # distances: no negative decade
    ax[1].set_xlabel("closest approach (m)")
    ax[1].set_ylabel("fraction of encounters")
    ax[1].set_title("closest approach per arm (ECDF)")
    ax[1].legend(fontsize=8)
    base = {r["encounter"]: r for r in rows if r["arm"] == cfg.baseline and not r.get("error")}
    xlabel = f"{cfg.baseline} closest approach (m)"
    if not base:
        xlabel = "designed nominal miss (m)"
    for arm in arms:
        if arm == cfg.baseline:
            continue
        pts = []
        for r in rows:
            if r["arm"] != arm or r.get("error") or r.get("min_separation_m") is None:
                continue
            if base:
                b = base.get(r["encounter"])
                bx = None if b is None else b.get("min_separation_m")
            else:
                bx = r.get("nominal_miss_m")
            if bx is not None:
                pts.append((bx, r["min_separation_m"]))
        if pts:
            p = np.array(pts)
            ax[2].scatter(p[:, 0], p[:, 1], s=10, alpha=0.6, label=arm, color=colour[arm])
    ax[2].axhline(r_safe, color="k", ls="--", lw=1)
    ax[2].axvline(r_safe, color="k", ls="--", lw=1)
    ax[2].set_xlabel(xlabel)
    ax[2].set_ylabel("mitigated closest approach (m)")
    ax[2].set_title("per encounter: unmitigated vs mitigated")
    if ax[2].get_legend_handles_labels()[0]:
        ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _finite(obj):
    """JSON has no inf: an infinite bound is written as null."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and obj != obj or obj in (float("inf"), float("-inf")):
        return None
    return obj


def write_report(
    out_dir: str | Path, cfg: MetricsConfig | None = None, against: str | Path | None = None
) -> dict:
    """Write the three files; return the parsed figures (``metrics.json``'s content).
    ``against``: another campaign directory flown on the same encounters (e.g. the kinematic
    sim beside a SITL campaign): the report gains its agreement section
    (:mod:`companion.campaign.agreement`) and ``metrics.json`` its ``agreement`` key."""
    out_dir = Path(out_dir)
    cfg = cfg or MetricsConfig()
    meta_path = out_dir / "campaign.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    rows = RowFile(out_dir / "rows.jsonl").read()
    if not rows:
        raise FileNotFoundError(f"{out_dir}/rows.jsonl: no rows to report on")
    arms = [a for a in meta.get("arms", []) if any(r["arm"] == a for r in rows)]
    arms += sorted({r["arm"] for r in rows} - set(arms))
    summary = summarise(rows, arms, cfg)
    r_safe = next((r["safe_radius_m"] for r in rows if r.get("safe_radius_m")), 50.0)
    focus = "swerve" if "swerve" in arms else arms[0]
    sims = sorted({r["sim"] for r in rows})
    n_enc = len({r["encounter"] for r in rows})
    errors = [r for r in rows if r.get("error")]
    md = [
        f"# Campaign report: {out_dir}",
        "",
        f"- model: {meta.get('model') or 'given scenario files'}; seed {meta.get('seed')}; "
        f"{n_enc} encounters; arms {', '.join(arms)}; sim {', '.join(sims)}",
        f"- rows: {len(rows)} ({len(errors)} with an error, left out of the figures)",
        f"- definitions: companion/campaign/metrics.py (Wilson 95 % intervals; risk ratio paired "
        f"by encounter vs {cfg.baseline}, percentile bootstrap of {cfg.n_boot} resamples, seed "
        f"{cfg.seed}; NMAC-like radius {cfg.nmac_radius_m:g} m; nuisance: {cfg.baseline} cleared "
        f"by > {cfg.well_clear_m:g} m and the arm deviated > {cfg.deviation_m:g} m further "
        f"from the nominal path than {cfg.baseline} did)",
        "",
        "## Per arm",
        "",
        *_table(summary, cfg),
        "",
        "![campaign](report.png)",
        "",
        f"## The ten worst encounters of `{focus}`",
        "",
        "| encounter | class | intruders | legs | LoS | "
        + " | ".join(f"closest {a} (m)" for a in arms)
        + " | replay in the SITL |",
        "|---|---|---|---|---|" + "---|" * len(arms) + "---|",
    ]
    by = {(r["encounter"], r["arm"]): r for r in rows}
    for r in _worst(rows, focus):
        seps = []
        for a in arms:
            o = by.get((r["encounter"], a))
            seps.append(
                "n/a"
                if o is None or o.get("min_separation_m") is None
                else f"{o['min_separation_m']:.1f}"
            )
        md.append(
            f"| {r['encounter']} | {r.get('class')} | {r.get('intruders')} | {r.get('legs')} | "
            f"{r.get('losses_of_separation')} | "
            + " | ".join(seps)
            + f" | `{replay_command(out_dir, r)}` |"
        )
    agreement = None
    if against is not None:
        other_rows = RowFile(Path(against) / "rows.jsonl").read()
        if not other_rows:
            raise FileNotFoundError(f"{against}/rows.jsonl: no rows to compare with")
        agreement = compare(rows, other_rows, arms)
        md += ["", *markdown(agreement, ", ".join(sims), str(against))]
    if errors:
        md += ["", "## Errors", ""]
        md += [f"- {r['encounter']} / {r['arm']}: {r['error']}" for r in errors[:20]]
    (out_dir / "report.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    _plot(out_dir / "report.png", rows, summary, arms, cfg, r_safe)
    figures = {"config": cfg.__dict__, "campaign": meta, "summary": summary}
    if agreement is not None:
        figures["agreement"] = {"against": str(against), "arms": agreement}
    (out_dir / "metrics.json").write_text(json.dumps(_finite(figures), indent=2) + "\n")
    return figures
