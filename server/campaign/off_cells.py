"""Recovery OFF per cell: raw hub-snag events per 10 m and planning success (issue 21).

The conservatism calibration (docs/conservatism.md, "Calibration") is judged on the table1
campaign with recovery OFF: raw hub-snag events per 10 m at least halved against the code
before the calibration, planning success down by at most 5 points. This table gives both
numbers per cell (site x configuration), per site and for the whole campaign, so the same
campaign run at two commits is compared by reading two reports.

- raw hub-snag events: every failure event of the paper's class "hub snag" (the observer's
  class, ``aggregate.trial_row``), whether an operator cleared it or it ended the trial;
  per 10 m of the distance the cell's trials drove;
- planning success: the share of the cell's trials that ran (errors excluded, and counted in
  their own column) whose planner never gave up, i.e. that did not end with the navigator's
  "planning" failure (a goal no path reaches after its retries).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from server.campaign.aggregate import MIN_DISTANCE_M, TrialRow
from server.campaign.table1 import columns_for, config_label

HUB_SNAG_CLASS = "hub snag"
"""The paper's failure class counted (``paper_table.FAILURE_CLASSES``)."""
PLANNING_FAILURE = "planning"
"""The navigator's failure class of a goal no path reaches (``Navigator._fail``)."""


def off_cell(rows: Sequence[TrialRow]) -> dict[str, Any]:
    """The numbers of one group of recovery-OFF trials (module docstring)."""
    counted = [r for r in rows if r.counted]
    dist = sum(r.distance_m for r in counted if math.isfinite(r.distance_m))
    snags = sum(c == HUB_SNAG_CLASS for r in counted for c in r.raw_event_classes)
    planning_failed = sum(r.failure_kind == PLANNING_FAILURE for r in counted)
    return {"trials": len(rows), "errors": len(rows) - len(counted), "distance_m": round(dist, 2),
            "hub_snag_events": snags,
            "hub_snags_per_10m": round(10.0 * snags / dist, 4) if dist >= MIN_DISTANCE_M else math.nan,
            "planning_failures": planning_failed,
            "planning_success": round(1.0 - planning_failed / len(counted), 4) if counted else math.nan}


def off_cell_rows(rows: Sequence[TrialRow]) -> list[dict[str, Any]]:
    """One row per (site, configuration) with recovery-OFF trials, then per site ("all"
    configurations), then the campaign ("all", "all"); empty without OFF trials."""
    off = [r for r in rows if not r.recovery]
    out: list[dict[str, Any]] = []
    for site in sorted({r.site_name for r in off}):
        sel = [r for r in off if r.site_name == site]
        for cfg in columns_for(sel):
            cell = [r for r in sel if r.config == cfg]
            if cell:
                out.append({"site": site, "configuration": config_label(cfg), **off_cell(cell)})
        out.append({"site": site, "configuration": "all", **off_cell(sel)})
    if off:
        out.append({"site": "all", "configuration": "all", **off_cell(off)})
    return out


def _num(v: float, d: int) -> str:
    return "-" if not math.isfinite(v) else f"{v:.{d}f}"


def _pct(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{100.0 * v:.1f} %"


def off_cells_markdown(cells: Sequence[dict[str, Any]]) -> str:
    """The table of ``off_cell_rows`` as Markdown."""
    if not cells:
        return "No trial ran with recovery OFF."
    lines = ["| site | configuration | trials (errors) | dist. [m] | raw hub snags | per 10 m "
             "| planning failures | planning success |", "|---|---|---|---|---|---|---|---|"]
    for c in cells:
        lines.append(f"| {c['site']} | {c['configuration']} | {c['trials']} ({c['errors']}) "
                     f"| {c['distance_m']:.1f} | {c['hub_snag_events']} | {_num(c['hub_snags_per_10m'], 3)} "
                     f"| {c['planning_failures']} | {_pct(c['planning_success'])} |")
    return "\n".join(lines)
