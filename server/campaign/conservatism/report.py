"""The conservatism report's numbers and files: confusion matrices, CSV, Markdown.

A row is one (sample, mode) of ``evaluate_samples``. Its cell of the confusion matrix pairs
the planner's verdict with the physics' outcome ("clean" is the only physics pass):

- TA (true accept): accepted, driven cleanly;  FA (false accept): accepted, physics failed;
- FR (false reject): rejected, driven cleanly;  TR (true reject): rejected, physics failed.

``fa_rate`` = FA / accepted and ``fr_rate`` = FR / rejected; rows whose chunk failed
(outcome "error") are counted apart, never dropped. A failure "at start" is one whose
condition held at the settled start already (tilted past the tip-over limit, or a hub on the
terrain): the simulator drops the rover level with its limbs nominal, not in the planner's
settled stance, so such a failure may be the placement's rather than the motion's.
"""

from __future__ import annotations

import csv
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from server.autonomy.rover_spec import DEFAULT_SPEC
from server.campaign.conservatism.hazards import HAZARD_CLASSES
from server.campaign.conservatism.outcome import OUTCOMES, OutcomeThresholds
from server.campaign.conservatism.verdict import MODES, REASONS

CELLS: tuple[str, ...] = ("TA", "FA", "FR", "TR")
START_TEXT = {"settled": "in the planner's settled tilt", "level": "level"}
"""How the simulated rover was set down at each start (``ConservatismRun.start``)."""
CSV_SKIP: frozenset[str] = frozenset({"trace"})
"""Row keys left out of the CSV (the traces go to the JSON and the figures)."""


def cell_of(row: dict[str, Any]) -> str | None:
    """The confusion cell of a row, None for an error row."""
    if row.get("outcome") == "error" or row.get("accepted") is None:
        return None
    acc, clean = bool(row["accepted"]), bool(row["clean"])
    return ("TA" if clean else "FA") if acc else ("FR" if clean else "TR")


def failed_at_start(row: dict[str, Any], thresholds: OutcomeThresholds | None = None) -> bool:
    """The row's physics failed and the settled start was already tilted past the tip-over limit
    or had a hub on the terrain (module docstring)."""
    th = thresholds or OutcomeThresholds.of(DEFAULT_SPEC)
    if row.get("clean") is not False:
        return False
    return float(row.get("start_tilt_deg") or 0.0) > th.tip_over_deg or bool(row.get("hub_contact_at_start"))


def confusion(rows: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Counts of the four cells, errors, and the two rates (None when undefined)."""
    counts = Counter(cell_of(r) for r in rows)
    out: dict[str, Any] = {c: int(counts.get(c, 0)) for c in CELLS}
    out["errors"] = int(counts.get(None, 0))
    accepted, rejected = out["TA"] + out["FA"], out["FR"] + out["TR"]
    out["n"] = accepted + rejected
    out["fa_rate"] = round(out["FA"] / accepted, 4) if accepted else None
    out["fr_rate"] = round(out["FR"] / rejected, 4) if rejected else None
    return out


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The report's tables as a JSON-able dict (keys stable: add, never rename)."""
    by_mode = {m: confusion(r for r in rows if r["mode"] == m) for m in MODES}
    by_hazard: dict[str, dict[str, Any]] = {}
    for h in HAZARD_CLASSES:
        hr = [r for r in rows if r["hazard"] == h]
        if hr:
            by_hazard[h] = {m: confusion(r for r in hr if r["mode"] == m) for m in MODES}
    reasons: dict[str, dict[str, dict[str, int]]] = {}
    for m in MODES:
        rej = [r for r in rows if r["mode"] == m and cell_of(r) in ("FR", "TR")]
        reasons[m] = {k: {"clean": sum(1 for r in rej if r["reason"] == k and r["clean"]),
                          "failed": sum(1 for r in rej if r["reason"] == k and not r["clean"])}
                      for k in REASONS if any(r["reason"] == k for r in rej)}
    outcomes: dict[str, dict[str, dict[str, int]]] = {}
    for m in MODES:
        outcomes[m] = {}
        for verdict, acc in (("accepted", True), ("rejected", False)):
            c = Counter(r["outcome"] for r in rows if r["mode"] == m and r["accepted"] is acc)
            outcomes[m][verdict] = {o: int(c[o]) for o in OUTCOMES if c[o]}
    at_start = {m: {c: sum(1 for r in rows if r["mode"] == m and cell_of(r) == c and failed_at_start(r))
                    for c in ("FA", "TR")} for m in MODES}
    return {"overall": confusion(rows), "by_mode": by_mode, "by_hazard": by_hazard,
            "reject_reasons": reasons, "outcomes": outcomes, "failed_at_start": at_start}


def false_cases(rows: Sequence[dict[str, Any]], cell: str) -> list[dict[str, Any]]:
    """The rows of one cell ("FA" or "FR"), in sample order."""
    return [r for r in rows if cell_of(r) == cell]


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """One line per row, every key but the traces (columns: the union, first-seen order)."""
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in CSV_SKIP and k not in cols]
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    tmp.replace(path)
    return path


def _fmt(v: Any) -> str:
    return "-" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v))


def _conf_line(label: str, c: dict[str, Any]) -> str:
    return (f"| {label} | {c['n']} | {c['TA']} | {c['FA']} | {c['FR']} | {c['TR']} | "
            f"{_fmt(c['fa_rate'])} | {_fmt(c['fr_rate'])} | {c['errors']} |")


def _case_lines(rows: Sequence[dict[str, Any]], limit: int = 15) -> list[str]:
    out = ["| sample | mode | hazard | start (x, y) | length m | verdict | outcome | at start | progress m | "
           "hub s | tilt deg (start) | lift m | monitor |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows[:limit]:
        verdict = "accept" if r["accepted"] else f"reject: {r['reason']}"
        out.append(f"| {r['index']} | {r['mode']} | {r['hazard']} | ({r['start_x']:.2f}, {r['start_y']:.2f}) | "
                   f"{r['length_m']:.2f} | {verdict} | {r['outcome']} | {'yes' if failed_at_start(r) else 'no'} | "
                   f"{r['progress_m']:.2f} | {r['hub_contact_s']:.2f} | {r['peak_tilt_deg']:.1f} "
                   f"({r['start_tilt_deg']:.1f}) | {r['max_wheel_lift_m']:.2f} | "
                   f"{r['monitor_kinds'] or '-'} |")
    if len(rows) > limit:
        out.append(f"\n({len(rows) - limit} more in the CSV.)")
    return out


def markdown(meta: dict[str, Any], summary: dict[str, Any], rows: Sequence[dict[str, Any]],
             figures: dict[str, str]) -> str:
    """The report as Markdown (figures linked by their file names)."""
    head = "| class | n | TA | FA | FR | TR | FA / accepted | FR / rejected | errors |"
    rule = "|---|---|---|---|---|---|---|---|---|"
    lines = [f"# Conservatism report: site {meta['site']} ({meta['seeds_kind']} seeds)", "",
             f"Site {meta['site']}, {meta['size_m']:g} m, site seed {meta['site_seed']}, sampler seed "
             f"{meta['sample_seed']} (seed index {meta['index']}, {meta['seeds_kind']}). {meta['samples']} "
             f"motions, each judged and driven in {', '.join(meta['modes'])} mode: {meta['rows']} rows. "
             f"Simulated starts set down {START_TEXT.get(str(meta.get('start')), 'level')}.",
             f"Command: `{meta.get('command', '')}`. Commit {meta.get('commit', '?')}."
             + (f" Report rewritten by `{meta['rewritten_by']['command']}` at commit "
                f"{meta['rewritten_by']['commit']}." if meta.get("rewritten_by") else ""), "",
             "TA/FA: the planner accepted and the physics drove it cleanly / failed; FR/TR: it rejected "
             "and the physics drove it cleanly / failed. Only a `clean` outcome is a physics pass.", "",
             "## Confusion by mode", "", head, rule]
    lines += [_conf_line(m, summary["by_mode"][m]) for m in meta["modes"]]
    lines += [_conf_line("all", summary["overall"]), "", "## Confusion by hazard class and mode", "",
              head, rule]
    for h, per_mode in summary["by_hazard"].items():
        lines += [_conf_line(f"{h} / {m}", per_mode[m]) for m in meta["modes"]]
    lines += ["", "## Rejections by reason (physics clean / failed)", "",
              "| mode | " + " | ".join(REASONS) + " |", "|---|" + "---|" * len(REASONS)]
    for m in meta["modes"]:
        rr = summary["reject_reasons"][m]
        cells = [f"{rr[k]['clean']} / {rr[k]['failed']}" if k in rr else "-" for k in REASONS]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines += ["", "## Physics outcomes by verdict", "", "| mode | verdict | " + " | ".join(OUTCOMES) + " |",
              "|---|---|" + "---|" * len(OUTCOMES)]
    for m in meta["modes"]:
        for verdict in ("accepted", "rejected"):
            oc = summary["outcomes"][m][verdict]
            lines.append(f"| {m} | {verdict} | " + " | ".join(str(oc.get(o, 0)) for o in OUTCOMES) + " |")
    fs = summary["failed_at_start"]
    lines += ["", "Failures already present at the settled start (tilt past the tip-over limit or a hub "
              "on the terrain; the simulator drops the rover level, not in the planner's stance): "
              + "; ".join(f"{m}: {fs[m]['FA']} of the false accepts, {fs[m]['TR']} of the true rejects"
                          for m in meta["modes"]) + "."]
    for cell, title in (("FA", "False accepts (planner yes, physics failed)"),
                        ("FR", "False rejects (planner no, physics clean)")):
        cases = false_cases(rows, cell)
        lines += ["", f"## {title}: {len(cases)}", ""]
        if cases:
            lines += _case_lines(cases)
        if cell in figures:
            lines += ["", f"![{title}]({figures[cell]})"]
    if "confusion" in figures:
        lines += ["", "## Figure", "", f"![confusion by hazard class]({figures['confusion']})"]
    lines += ["", "## Hazard classes of the site (fraction of nodes)", "",
              "| " + " | ".join(meta["hazard_fractions"]) + " |", "|" + "---|" * len(meta["hazard_fractions"]),
              "| " + " | ".join(f"{v:.4f}" for v in meta["hazard_fractions"].values()) + " |"]
    if meta["errors"]:
        lines += ["", "## Errors", ""] + [f"- {e.splitlines()[-1] if e else e}" for e in meta["errors"]]
    return "\n".join(lines) + "\n"
