"""The campaign report: Table I beside the paper, recovery's effect, failures by class.

``write_report(out_dir)`` reads ``<out>/campaign.sqlite`` and writes into ``out_dir``:
report.md (everything), table1.csv (long format: ours and paper per site, configuration,
metric and recovery setting), recovery.csv, failures.csv, trials.csv, off_cells.csv (recovery
OFF per cell: raw hub snags per 10 m, planning success; ``off_cells``), report.json (a summary,
including any Table I entry left empty) and the figures (fig4_sites.png, fig5/...).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.seeds import seeds_kind
from server.campaign.aggregate import MIN_DISTANCE_M, TrialRow, cell_stats, trial_row
from server.campaign.off_cells import off_cell_rows, off_cells_markdown
from server.campaign.paper_table import (
    FAILURE_CLASSES,
    PAPER_CELLS,
    PAPER_FAILURE_COUNTS,
    PAPER_SITE_TOTALS,
    PAPER_TOTAL,
    ConfigKey,
    PaperCell,
)
from server.campaign.progress import format_duration
from server.campaign.provenance import UNKNOWN
from server.campaign.recovery_pairs import pairs_markdown, pairs_summary, recovery_pairs
from server.campaign.store import DB_NAME, CampaignStore
from server.campaign.table1 import (
    TableEntry,
    columns_for,
    config_label,
    missing_entries,
    table1_entries,
    table1_markdown,
)
from server.campaign.trials import TrialRecord


@dataclass
class ReportFiles:
    """What write_report wrote, and whether Table I is complete."""

    markdown: Path
    csvs: list[Path]
    figures: list[Path]
    missing: list[str] = field(default_factory=list)
    figure_notes: list[str] = field(default_factory=list)


def _f(v: float, d: int = 2) -> str:
    return "-" if not math.isfinite(v) else f"{v:.{d}f}"


def _rate(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.2f}"


def _paper_for(site_id: int | None, cfg: ConfigKey | None) -> PaperCell | None:
    """The paper's cell (site, configuration), site total (cfg None) or total (both None)."""
    if site_id is None:
        return PAPER_TOTAL
    if cfg is None:
        return PAPER_SITE_TOTALS.get(site_id)
    return PAPER_CELLS.get((site_id, cfg))


def _per_10m(count: float, distance_m: float) -> float:
    return 10.0 * count / distance_m if distance_m >= MIN_DISTANCE_M else math.nan


def recovery_rows(rows: Sequence[TrialRow]) -> list[dict[str, Any]]:
    """Side by side per (site, configuration), per site and overall: disengagements with
    recovery OFF and ON, raw failure events, recoveries, and the paper's value.

    Rates are pooled (count / distance x 10, fail / 10 m), the paper's too (its failures
    over its distance: its per-cell rates, not its printed averages of rates). Errors
    count as one disengagement and one raw event each (``aggregate``).
    """
    groups: list[tuple[str, int | None, ConfigKey | None]] = []
    for sid, site in sorted({(r.site_id, r.site_name) for r in rows}):
        groups += [(site, sid, c) for c in sorted({r.config for r in rows
                                                    if r.site_name == site})]
        groups.append((site, sid, None))
    groups.append(("all", None, None))
    out = []
    for site, site_id, cfg in groups:
        sel = [r for r in rows if site == "all" or (r.site_name == site
                                                    and (cfg is None or r.config == cfg))]
        on = cell_stats([r for r in sel if r.recovery])
        off = cell_stats([r for r in sel if not r.recovery])
        paper = _paper_for(site_id, cfg)
        p_fail = None if paper is None or paper.failures is None else paper.failures
        p_dist = None if paper is None else paper.distance_m
        out.append({
            "site": site, "configuration": "all" if cfg is None else config_label(cfg),
            "trials_on": on.trials, "trials_off": off.trials,
            "rate_on_per_10m": on.rate_per_10m if on.trials else math.nan,
            "rate_off_per_10m": off.rate_per_10m if off.trials else math.nan,
            "raw_events_per_10m_on": on.raw_rate_per_10m if on.trials else math.nan,
            "recoveries_on": on.recoveries, "completed_on": on.completed,
            "completed_off": off.completed, "distance_on_m": on.distance_m,
            "distance_off_m": off.distance_m,
            "errors_on": on.errors, "errors_off": off.errors,
            "disengagements_on": on.failures, "disengagements_off": off.failures,
            "raw_events_on": on.raw_events, "raw_events_off": off.raw_events,
            "raw_events_per_10m_off": off.raw_rate_per_10m if off.trials else math.nan,
            "recoveries_off": off.recoveries,
            "paper_trials": None if paper is None else paper.trials,
            "paper_failures": p_fail, "paper_distance_m": p_dist,
            "paper_rate_per_10m": math.nan if p_fail is None or not p_dist
            else _per_10m(p_fail, p_dist),
        })
    return out


def redraw_counts(rows: Sequence[TrialRow]) -> dict[str, int]:
    """Trials that drew their goals, the rejected draws in all, the trials with any."""
    drawn = [r for r in rows if r.goal_redraws is not None]
    return {"trials_drawn": len(drawn), "redraws": sum(r.goal_redraws or 0 for r in drawn),
            "trials_redrawn": sum(bool(r.goal_redraws) for r in drawn)}


def _redraws_line(rows: Sequence[TrialRow]) -> str:
    c = redraw_counts(rows)
    if not c["trials_drawn"]:
        return ("Goals: no trial recorded a checked goal draw (fixed goals, or results from "
                "before the goal check).")
    return (f"Goals: {c['trials_drawn']} trials drew their goals and checked every leg to "
            "connect to its start on the traversability graph; "
            f"**{c['redraws']} drawn goal sets were rejected and redrawn** "
            f"({c['trials_redrawn']} trials needed a redraw). See the trials table.")


def _off_semantics(rows: Sequence[TrialRow]) -> str:
    """One sentence: how the recovery-OFF trials treated a failure."""
    off = [r for r in rows if not r.recovery and r.counted]
    if not off:
        return "No trial ran with recovery OFF."
    old = sum(r.interventions is None for r in off)
    if old == len(off):
        return ("**Recovery OFF ended each trial at its first failure** (no operator "
                "intervention simulated): at most one disengagement per trial, where the "
                "paper's field trials went on after the operator cleared each failure.")
    n = sum(r.interventions or 0 for r in off)
    note = f" {old} OFF trials predate the simulated interventions." if old else ""
    return (f"Recovery OFF simulated the field team's interventions ({n} in all): at each "
            "failure the rover was set down past it on its path and the trial went on "
            f"toward its goal, as the paper's trials did.{note}")


def campaign_headline(rows: Sequence[TrialRow], rec: list[dict[str, Any]]) -> dict[str, Any]:
    """The campaign's numbers for the status page (the overall side-by-side row)."""
    total = next(r for r in rec if r["site"] == "all")
    out: dict[str, Any] = {"trials": len(rows), "errors": sum(not r.counted for r in rows)}
    for side in ("off", "on"):
        if total[f"trials_{side}"]:
            out[f"completed_{side}"] = f"{total[f'completed_{side}']} of {total[f'trials_{side}']}"
            out[f"distance_{side}_m"] = round(total[f"distance_{side}_m"], 1)
            out[f"disengagements_per_10m_{side}"] = round(total[f"rate_{side}_per_10m"], 3)
            out[f"raw_events_per_10m_{side}"] = round(total[f"raw_events_per_10m_{side}"], 3)
    out["paper_failures_per_10m"] = round(total["paper_rate_per_10m"], 3)
    out["goal_redraws"] = redraw_counts(rows)["redraws"]
    return out


def campaign_provenance(records: Sequence[TrialRecord],
                        last_run: dict[str, Any]) -> dict[str, Any]:
    """The commits and dates the campaign's trials ran at (from each trial's provenance;
    an errored trial, which has none, counts with the last run's)."""
    last = last_run.get("provenance") or {}
    provs = [(r.result or {}).get("provenance") or last for r in records]
    commits: dict[str, int] = {}
    for p in provs:
        c = str(p.get("commit") or UNKNOWN)
        commits[c] = commits.get(c, 0) + 1
    dates = sorted(str(p["date_utc"]) for p in provs if p.get("date_utc"))
    return {"commits": sorted(commits), "trials_per_commit": commits,
            "dirty": any(bool(p.get("dirty")) for p in provs),
            "date_utc": dates[-1] if dates else "", "first_date_utc": dates[0] if dates else "",
            "command": last.get("command"), "machine": last.get("machine"),
            "cpus": last.get("cpus"), "load_1_5_15": last.get("load_1_5_15")}


def _count_rate(n: int, rate: float, trials: int) -> str:
    return "not run" if not trials else f"{n} ({_rate(rate)})"


def _recovery_markdown(rec: list[dict[str, Any]]) -> str:
    lines = [
        "| Site | Configuration | Trials OFF / ON (errors) | Disengagements OFF (/10 m) "
        "| Disengagements ON (/10 m) | Raw failure events OFF / ON (/10 m) | Recoveries ON "
        "| Completed OFF / ON | Paper: failures (/10 m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rec:
        off = _count_rate(r["disengagements_off"], r["rate_off_per_10m"], r["trials_off"])
        on = _count_rate(r["disengagements_on"], r["rate_on_per_10m"], r["trials_on"])
        raw_off = _count_rate(r["raw_events_off"], r["raw_events_per_10m_off"], r["trials_off"])
        raw_on = _count_rate(r["raw_events_on"], r["raw_events_per_10m_on"], r["trials_on"])
        paper = "-" if r["paper_failures"] is None else \
            f"{r['paper_failures']} ({_rate(r['paper_rate_per_10m'])})"
        recov = str(r["recoveries_on"]) if r["trials_on"] else "-"
        lines.append(
            f"| {r['site']} | {r['configuration']} | {r['trials_off']} ({r['errors_off']}) / "
            f"{r['trials_on']} ({r['errors_on']}) | {off} | {on} | {raw_off} / {raw_on} "
            f"| {recov} | {r['completed_off']} / {r['completed_on']} | {paper} |"
        )
    return "\n".join(lines)


def failure_rows(rows: Sequence[TrialRow]) -> list[dict[str, Any]]:
    """Disengagements and raw events by the paper's classes, per recovery setting and site."""
    out = []
    for recovery in sorted({r.recovery for r in rows}, reverse=True):
        sel = [r for r in rows if r.recovery == recovery]
        for site in [*sorted({r.site_name for r in sel}), "all"]:
            s = cell_stats([r for r in sel if site == "all" or r.site_name == site])
            for cls in FAILURE_CLASSES:
                out.append({"recovery": recovery, "site": site, "class": cls,
                            "disengagements": s.failure_classes[cls],
                            "raw_events": s.raw_event_classes[cls],
                            "paper_all_sites": PAPER_FAILURE_COUNTS[cls] if site == "all" else ""})
    return out


def _failures_markdown(frows: list[dict[str, Any]]) -> str:
    keys = list(dict.fromkeys((r["recovery"], r["site"]) for r in frows))
    head = " | ".join(f"{s} ({'rec on' if rec else 'rec off'})" for rec, s in keys)
    lines = [f"| Class | {head} | paper (38 trials) |", "|---|" + "---|" * (len(keys) + 1)]
    for cls in FAILURE_CLASSES:
        cells = []
        for k in keys:
            r = next(x for x in frows if (x["recovery"], x["site"]) == k and x["class"] == cls)
            cells.append(f"{r['disengagements']} ({r['raw_events']} raw)")
        lines.append(f"| {cls} | " + " | ".join(cells) + f" | {PAPER_FAILURE_COUNTS[cls]} |")
    return "\n".join(lines)


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> Path:
    with path.open("w", newline="") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return path


def _trial_dict(r: TrialRow) -> dict[str, Any]:
    d = asdict(r)
    d["raw_event_classes"] = ";".join(r.raw_event_classes)
    d["error"] = r.error.splitlines()[-1][:200] if r.error else ""
    return d


def _trials_markdown(rows: Sequence[TrialRow]) -> str:
    lines = ["| Trial | Seed | Status | Dist. [m] | Rot. [m] | Fail. | Raw ev. | Recov. "
             "| kJ/m | RMSE tracking [m] | Wall [s] | Goal redraws | RMSE traverse [m] "
             "| Truth to goal [m] | Estimate error [m] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        # Energy per metre of a trial that hardly moved is standing power over ~0 m.
        kj_m = r.energy_kj_per_m if r.distance_m >= MIN_DISTANCE_M else math.nan
        lines.append(
            f"| {r.trial_id} | {r.seed} | {r.status}{' (' + r.failure_class + ')' if r.failure_class else ''} "
            f"| {_f(r.distance_m, 1)} | {_f(r.rot_distance_m, 1)} | {r.failures} | {r.raw_events} "
            f"| {r.recoveries} | {_f(kj_m, 1)} | {_f(r.rmse_wheel_contact_m, 3)} "
            f"| {r.wall_s:.0f} | {'-' if r.goal_redraws is None else r.goal_redraws} "
            f"| {_f(r.rmse_traverse_m, 3)} | {_f(r.goal_error_truth_m, 2)} "
            f"| {_f(r.estimate_error_at_goal_m, 2)} |"
        )
    return "\n".join(lines)


def write_report(out_dir: str | Path, figures: bool = True) -> ReportFiles:
    """Write the report files of the campaign stored in ``out_dir``; returns what was written."""
    out = Path(out_dir)
    if not (out / DB_NAME).is_file():
        raise InvalidInput(f"{out} holds no campaign ({DB_NAME} missing): run `rover campaign run` first")
    with CampaignStore(out) as store:
        records = store.records()
        spec = store.get_meta("spec") or {}
        last_run = store.get_meta("last_run") or {}
    rows = [trial_row(r) for r in records]
    entries: list[TableEntry] = []
    md = [f"# Campaign report: {spec.get('name', out.name)}", "",
          spec.get("description", ""), "",
          f"Trials stored: {len(rows)} (all in the tables; {sum(not r.counted for r in rows)} "
          f"errors, each counted as a trial that failed). Last run: {last_run.get('ran', '?')} trials "
          f"on {last_run.get('backend', '?')} in {last_run.get('wall', '?')} wall time; "
          f"sum of trial wall times {format_duration(sum(r.wall_s for r in rows))}.", "",
          "Cells read 'ours (paper)'. Failures are disengagements (failure events recovery did "
          "not clear). The paper's system had no recovery, so its numbers compare most directly "
          "with the recovery-OFF table when one was run. A 1-mode trial drives in its cell's "
          "`single_mode`: by default active suspension throughout, as the paper's single-mode "
          "trials did; 2-mode trials let the planner pick the mode per pose.", ""]
    for recovery in sorted({r.recovery for r in rows}, reverse=True):
        e = table1_entries(rows, recovery)
        entries.extend(e)
        md += [f"## Table I, recovery {'ON' if recovery else 'OFF'}", "", table1_markdown(e), ""]
    md += [_redraws_line(rows), ""]
    rec = recovery_rows(rows)
    md += ["## Disengagements with recovery OFF and ON, beside the paper", "",
           "Trial k of every cell on a site shares its seed, so OFF and ON rows of one "
           "configuration ran the same seeded sites. A disengagement is a failure the "
           "operator had to clear (with recovery OFF every failure event is one); raw "
           "failure events are every snag/stuck/collapse/overheat event, recovered or not. "
           "An errored trial (crash, wall-clock timeout) counts as one of each. Rates are "
           "pooled: count / distance x 10; the paper's from its failures and distance "
           "(its system had no recovery: compare it with OFF).", "",
           _off_semantics(rows), "", _recovery_markdown(rec), ""]
    pairs = recovery_pairs(rows)
    if pairs:
        md += ["## Recovery pairs: the same seed without and with recovery", "",
               pairs_markdown(pairs), ""]
    frows = failure_rows(rows)
    md += ["## Failures by class", "", "Disengagements (raw events in brackets).", "",
           _failures_markdown(frows), ""]
    off_cells = off_cell_rows(rows)
    md += ["## Recovery OFF per cell: raw hub snags and planning success", "",
           "Raw hub-snag events (cleared by an operator or not) per 10 m driven, and the share "
           "of the trials that ran whose planner never gave up (no 'planning' failure): the "
           "numbers the conservatism calibration is judged by (docs/conservatism.md).", "",
           off_cells_markdown(off_cells), ""]
    md += ["## Trials", "", _trials_markdown(rows), ""]
    errors = [r for r in rows if not r.counted]
    if errors:
        md += ["## Errors (in every table: each a trial, an error and one failure)", ""]
        md += [f"- {r.trial_id}: {(r.error.splitlines() or ['?'])[-1][:300]}" for r in errors]
        md.append("")
    csvs = [
        _write_csv(out / "table1.csv", [asdict(e) for e in entries]),
        _write_csv(out / "recovery.csv", rec),
        _write_csv(out / "failures.csv", frows),
        _write_csv(out / "trials.csv", [_trial_dict(r) for r in rows]),
    ]
    if off_cells:
        csvs.append(_write_csv(out / "off_cells.csv", off_cells))
    if pairs:
        csvs.append(_write_csv(out / "recovery_pairs.csv", [
            {"site": p.site, "configuration": p.configuration, "seed": p.seed,
             "off_status": p.off.status, "off_failure_kind": p.off.failure_kind,
             "off_distance_m": p.off.distance_m, "on_status": p.on.status,
             "on_failure_kind": p.on.failure_kind, "on_distance_m": p.on.distance_m,
             "on_recoveries": p.on.recoveries, "snag_ended_off": p.snag_ended,
             "saved": p.saved} for p in pairs]))
    files = ReportFiles(markdown=out / "report.md", csvs=csvs, figures=[],
                        missing=missing_entries(entries))
    if figures:
        # matplotlib (and the site generator's open3d) load only when figures are drawn
        from server.campaign.report_figures import write_figures

        files.figures, files.figure_notes = write_figures(records, out)
        md += ["## Figures", ""]
        md += [f"![{p.stem}]({p.relative_to(out)})" for p in files.figures]
        md += [f"- {n}" for n in files.figure_notes]
        md.append("")
    if files.missing:
        md += ["## Incomplete Table I entries", ""] + [f"- {m}" for m in files.missing]
    files.markdown.write_text("\n".join(md) + "\n")
    summary = {
        "campaign": spec.get("name"), "trials": len(rows), "errors": len(errors),
        "headline": campaign_headline(rows, rec),
        "seeds_kind": seeds_kind([r.seed for r in rows]),
        "provenance": campaign_provenance(records, last_run),
        "columns": [config_label(c) for c in columns_for(rows)], "missing": files.missing,
        "figures": [str(p.relative_to(out)) for p in files.figures], "last_run": last_run,
        "recovery_pairs": pairs_summary(pairs), "goal_redraws": redraw_counts(rows),
        "off_cells": off_cells,
    }
    (out / "report.json").write_text(json.dumps(summary, indent=2))
    return files
