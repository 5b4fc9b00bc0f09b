"""Table I of a campaign, ours beside the paper's, as long-format rows and Markdown.

One table per recovery setting present. Rows per site: trials (errored ones included),
completed, errors, distance, rotational distance, failures (an error counts as one),
disengagement rate, average energy efficiency; columns: the paper's four configurations
(then any other configuration the campaign ran), and the Total / Avg. column. The paper
reports no completions or errors ('-').
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from server.campaign.aggregate import (
    CellStats,
    TrialRow,
    cell_stats,
    site_average_energy,
    site_average_rate,
    weighted_average_rate,
)
from server.campaign.paper_table import (
    PAPER_CELLS,
    PAPER_COLUMNS,
    PAPER_SITE_TOTALS,
    PAPER_TOTAL,
    ConfigKey,
    Metric,
)

METRICS: tuple[tuple[Metric, str, int], ...] = (
    ("trials", "Num. Trials", 0),
    ("completed", "Completed (true pose at the goal)", 0),
    ("errors", "Num. Errors (crash, timeout)", 0),
    ("distance_m", "Dist. [m]", 1),
    ("rot_distance_m", "Rot. Dist. [m]", 2),
    ("failures", "Num. Failures (errors included)", 0),
    ("rate_per_10m", "Disengagement Rate [fail/10m]", 2),
    ("energy_kj_per_m", "Avg. Eng. Eff. [kJ/m]", 1),
)
"""(metric, Table I row label, decimals)."""


@dataclass(frozen=True)
class TableEntry:
    """One number of Table I: ours and the paper's (None = no value / '-')."""

    recovery: bool
    site: str
    site_id: int
    column: str
    metric: str
    ours: float | None
    paper: float | None


def config_label(key: ConfigKey) -> str:
    """'global single 1-mode' for ("global", "single", 1)."""
    return f"{key[0]} {key[1]} {key[2]}-mode"


def columns_for(rows: Sequence[TrialRow]) -> list[ConfigKey]:
    """The paper's columns first, then the other configurations present (sorted)."""
    extra = sorted({r.config for r in rows} - set(PAPER_COLUMNS))
    return list(PAPER_COLUMNS) + extra


def _value(s: CellStats, metric: Metric) -> float | None:
    if metric == "trials":
        return float(s.trials)
    if s.trials == 0:
        return None
    value = {
        "completed": float(s.completed),
        "errors": float(s.errors),
        "distance_m": s.distance_m,
        "rot_distance_m": s.rot_distance_m,
        "failures": float(s.failures),
        "rate_per_10m": s.rate_per_10m,
        "energy_kj_per_m": s.energy_kj_per_m,
    }[metric]
    return value if math.isfinite(value) else None


def table1_entries(rows: Sequence[TrialRow], recovery: bool) -> list[TableEntry]:
    """Long-format Table I for the trials with this recovery setting."""
    rows = [r for r in rows if r.recovery == recovery]
    cols = columns_for(rows)
    out: list[TableEntry] = []
    sites = sorted({(r.site_id, r.site_name) for r in rows})
    all_cells: list[CellStats] = []
    for site_id, site_name in sites:
        site_rows = [r for r in rows if r.site_name == site_name]
        cells = {c: cell_stats([r for r in site_rows if r.config == c]) for c in cols}
        all_cells.extend(cells.values())
        for c in cols:
            paper = PAPER_CELLS.get((site_id, c))
            for metric, _, _ in METRICS:
                p = paper.get(metric) if paper is not None else None
                if paper is None and metric == "trials" and c in PAPER_COLUMNS:
                    p = 0.0  # the paper ran no trial of this configuration here
                out.append(TableEntry(recovery, site_name, site_id, config_label(c), metric,
                                      _value(cells[c], metric), p))
        total = cell_stats(site_rows)
        paper_total = PAPER_SITE_TOTALS.get(site_id)
        for metric, _, _ in METRICS:
            ours = _value(total, metric)
            if metric == "rate_per_10m":
                ours = site_average_rate(list(cells.values()))
            elif metric == "energy_kj_per_m":
                ours = site_average_energy(site_rows)
            ours = ours if ours is None or math.isfinite(ours) else None
            p = paper_total.get(metric) if paper_total is not None else None
            out.append(TableEntry(recovery, site_name, site_id, "Total / Avg.", metric, ours, p))
    everything = cell_stats(rows)
    overall = {
        "trials": float(everything.trials),
        "completed": float(everything.completed),
        "errors": float(everything.errors),
        "distance_m": everything.distance_m,
        "failures": float(everything.failures),
        "rate_per_10m": weighted_average_rate(all_cells),
        "pooled_rate_per_10m": everything.rate_per_10m,
    }
    paper_all: dict[str, float | None] = {
        "trials": float(PAPER_TOTAL.trials), "completed": None, "errors": None,
        "distance_m": PAPER_TOTAL.distance_m,
        "failures": float(PAPER_TOTAL.failures or 0), "rate_per_10m": PAPER_TOTAL.rate_per_10m,
        "pooled_rate_per_10m": 10.0 * (PAPER_TOTAL.failures or 0) / (PAPER_TOTAL.distance_m or 1.0),
    }
    for name, value in overall.items():
        out.append(TableEntry(recovery, "all", 0, "Total", name,
                              value if math.isfinite(value) else None, paper_all[name]))
    return out


def _fmt(v: float | None, digits: int) -> str:
    if v is None:
        return "-"
    return f"{v:.{digits}f}" if digits else f"{int(round(v))}"


def _pair(e: TableEntry, digits: int) -> str:
    """'ours (paper)' for the paper's columns and totals; ours alone for other configurations."""
    ours = _fmt(e.ours, digits)
    paper_columns = {config_label(c) for c in PAPER_COLUMNS} | {"Total / Avg."}
    return f"{ours} ({_fmt(e.paper, digits)})" if e.column in paper_columns else ours


def table1_markdown(entries: Sequence[TableEntry]) -> str:
    """Markdown of one recovery setting's entries: 'ours (paper)' in every cell."""
    digits = {m: d for m, _, d in METRICS}
    labels = {m: lab for m, lab, _ in METRICS}
    cols: list[str] = []
    for e in entries:
        if e.site != "all" and e.column not in cols:
            cols.append(e.column)
    lines = ["| Site | Metric | " + " | ".join(cols) + " |",
             "|---|---|" + "---|" * len(cols)]
    sites = [s for s in dict.fromkeys(e.site for e in entries) if s != "all"]
    index = {(e.site, e.column, e.metric): e for e in entries}
    for site in sites:
        for metric, _, _ in METRICS:
            cells = [_pair(index[(site, c, metric)], digits[metric]) for c in cols]
            lines.append(f"| {site} | {labels[metric]} | " + " | ".join(cells) + " |")
    totals = [e for e in entries if e.site == "all"]
    names = {"trials": ("Total Number of Trials (errors included)", 0),
             "completed": ("Completed", 0), "errors": ("Errors (crash, wall-clock timeout)", 0),
             "distance_m": ("Total Translational Distance [m]", 1),
             "failures": ("Total Number of Failures (an error counts as one)", 0),
             "rate_per_10m": ("Disengagement Rate [fail/10m] (trial-weighted, as the paper)", 2),
             "pooled_rate_per_10m": ("Disengagement Rate [fail/10m] (all failures / all distance)", 2)}
    lines.append("")
    lines.append("| Campaign total | ours (paper) |")
    lines.append("|---|---|")
    for e in totals:
        name, d = names[e.metric]
        lines.append(f"| {name} | {_fmt(e.ours, d)} ({_fmt(e.paper, d)}) |")
    return "\n".join(lines)


def missing_entries(entries: Sequence[TableEntry]) -> list[str]:
    """Entries of configurations that ran (trials > 0) but have no number: should be none."""
    ran = {(e.recovery, e.site, e.column) for e in entries
           if e.metric == "trials" and (e.ours or 0) > 0}
    return [f"recovery {'on' if e.recovery else 'off'} / {e.site} / {e.column} / {e.metric}"
            for e in entries if (e.recovery, e.site, e.column) in ran and e.ours is None]
