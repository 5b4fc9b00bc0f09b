"""The campaign report: Table I beside the paper, recovery's effect, failures by class.

``write_report(out_dir)`` reads ``<out>/campaign.sqlite`` and writes into ``out_dir``:
report.md (everything), table1.csv (long format: ours and paper per site, configuration,
metric and recovery setting), recovery.csv, failures.csv, trials.csv, report.json (a summary,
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
from server.campaign.aggregate import MIN_DISTANCE_M, TrialRow, cell_stats, trial_row
from server.campaign.paper_table import FAILURE_CLASSES, PAPER_FAILURE_COUNTS
from server.campaign.progress import format_duration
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


def recovery_rows(rows: Sequence[TrialRow]) -> list[dict[str, Any]]:
    """Per (site, configuration) and overall: disengagement rate with and without recovery."""
    groups = sorted({(r.site_name, r.config) for r in rows})
    out = []
    for site, cfg in [*groups, ("all", None)]:
        sel = [r for r in rows if site == "all" or (r.site_name == site and r.config == cfg)]
        on = cell_stats([r for r in sel if r.recovery])
        off = cell_stats([r for r in sel if not r.recovery])
        out.append({
            "site": site, "configuration": "all" if cfg is None else config_label(cfg),
            "trials_on": on.trials, "trials_off": off.trials,
            "rate_on_per_10m": on.rate_per_10m if on.trials else math.nan,
            "rate_off_per_10m": off.rate_per_10m if off.trials else math.nan,
            "raw_events_per_10m_on": on.raw_rate_per_10m if on.trials else math.nan,
            "recoveries_on": on.recoveries, "completed_on": on.completed,
            "completed_off": off.completed, "distance_on_m": on.distance_m,
            "distance_off_m": off.distance_m,
        })
    return out


def _recovery_markdown(rec: list[dict[str, Any]]) -> str:
    lines = [
        "| Site | Configuration | Trials on / off | Disengagements /10 m, recovery ON "
        "| Disengagements /10 m, recovery OFF | Raw failure events /10 m (ON) "
        "| Recoveries (ON) | Completed on / off |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rec:
        on = _rate(r["rate_on_per_10m"]) if r["trials_on"] else "not run"
        off = _rate(r["rate_off_per_10m"]) if r["trials_off"] else "not run"
        raw = _rate(r["raw_events_per_10m_on"]) if r["trials_on"] else "-"
        lines.append(
            f"| {r['site']} | {r['configuration']} | {r['trials_on']} / {r['trials_off']} | {on} "
            f"| {off} | {raw} | {r['recoveries_on']} | {r['completed_on']} / {r['completed_off']} |"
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
             "| kJ/m | RMSE [m] | Wall [s] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        # Energy per metre of a trial that hardly moved is standing power over ~0 m.
        kj_m = r.energy_kj_per_m if r.distance_m >= MIN_DISTANCE_M else math.nan
        lines.append(
            f"| {r.trial_id} | {r.seed} | {r.status}{' (' + r.failure_class + ')' if r.failure_class else ''} "
            f"| {_f(r.distance_m, 1)} | {_f(r.rot_distance_m, 1)} | {r.failures} | {r.raw_events} "
            f"| {r.recoveries} | {_f(kj_m, 1)} | {_f(r.rmse_wheel_contact_m, 3)} "
            f"| {r.wall_s:.0f} |"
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
          f"Trials stored: {len(rows)} ({sum(r.counted for r in rows)} in the tables, "
          f"{sum(not r.counted for r in rows)} errors). Last run: {last_run.get('ran', '?')} trials "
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
    rec = recovery_rows(rows)
    md += ["## Recovery's effect on the disengagement rate", "",
           "Trial k of every cell on a site shares its seed, so ON and OFF rows of one "
           "configuration ran the same seeded sites. Raw failure events are every snag/stuck/"
           "collapse/overheat event, recovered or not.", "", _recovery_markdown(rec), ""]
    pairs = recovery_pairs(rows)
    if pairs:
        md += ["## Recovery pairs: the same seed without and with recovery", "",
               pairs_markdown(pairs), ""]
    frows = failure_rows(rows)
    md += ["## Failures by class", "", "Disengagements (raw events in brackets).", "",
           _failures_markdown(frows), ""]
    md += ["## Trials", "", _trials_markdown(rows), ""]
    errors = [r for r in rows if not r.counted]
    if errors:
        md += ["## Errors (left out of the tables)", ""]
        md += [f"- {r.trial_id}: {(r.error.splitlines() or ['?'])[-1][:300]}" for r in errors]
        md.append("")
    csvs = [
        _write_csv(out / "table1.csv", [asdict(e) for e in entries]),
        _write_csv(out / "recovery.csv", rec),
        _write_csv(out / "failures.csv", frows),
        _write_csv(out / "trials.csv", [_trial_dict(r) for r in rows]),
    ]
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
        "columns": [config_label(c) for c in columns_for(rows)], "missing": files.missing,
        "figures": [str(p.relative_to(out)) for p in files.figures], "last_run": last_run,
        "recovery_pairs": pairs_summary(pairs),
    }
    (out / "report.json").write_text(json.dumps(summary, indent=2))
    return files
