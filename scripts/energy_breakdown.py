"""Where eq. (2)'s energy per metre goes, from missions' records (issue 19, item 5).

Reads the trials of a campaign output folder (its ``campaign.sqlite``) or the
``summary.json`` of ``rover mission run --out DIR`` missions, and prints per trial and per
cell the energy per metre split by joint group, term and activity (the mission's
``energy_breakdown``, ``server.autonomy.energy_breakdown``): limb copper while driving,
turning on the spot and standing, limb mechanical work, wheels, steering; the time shares
and the average speed; and beside it what the paper's exclusions would add (the 880 W hotel
load; standing through 45-120 s plans, as the paper's rover did). With ``--json OUT`` it
writes the per-cell numbers and the paper's ratios (site 2 / site 1 one-mode, two-mode /
one-mode at site 1, paired by replicate) with their spread, for ``rover report status``.

Usage:
    PYTHONPATH=. python scripts/energy_breakdown.py runs/energy19 [--json docs/results/energy19.json]
    PYTHONPATH=. python scripts/energy_breakdown.py runs/mission1/summary.json
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path
from typing import Any

from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.seeds import seeds_kind

DRIVE = frozenset({"drive"})
TURN = frozenset({"steer"})
MOVING_BACK = frozenset({"backing"})
PAPER_PLAN_S = (45.0, 120.0)
"""The paper's plan budget per plan (s, Sec. IV), spent standing."""
PAPER = {"site1_1mode": 23.3, "site1_2mode": 28.3, "site2_1mode": 57.6, "site2_2mode": 61.5,
         "site2_over_site1": 58.6 / 30.4, "two_over_one_site1": 28.3 / 23.3}
"""The paper's energy per metre (kJ/m, Table I) and its ratios (site averages 58.6 / 30.4)."""


def _trials(src: Path) -> list[dict[str, Any]]:
    """[{"cell", "replicate", "seed", "result"}] from a campaign folder or summary files."""
    if src.is_dir() and (src / "campaign.sqlite").is_file():
        from server.campaign.store import CampaignStore

        with CampaignStore(src) as store:
            return [{"cell": r.trial.cell, "replicate": r.trial.replicate, "seed": r.trial.seed,
                     "result": r.result, "state": r.state} for r in store.records()]
    if src.is_file():
        d = json.loads(src.read_text())
        cfg = d.get("config") or {}
        return [{"cell": f"site{cfg.get('site_id', '?')}", "replicate": 0,
                 "seed": cfg.get("seed", 0), "result": d, "state": "done"}]
    raise SystemExit(f"{src}: neither a campaign folder (campaign.sqlite) nor a summary.json")


def decompose(result: dict[str, Any]) -> dict[str, float]:
    """Energy per metre (kJ/m) by part, time shares and speed of one mission result."""
    d = float(result.get("distance_m") or 0.0)
    acts = (result.get("energy_breakdown") or {}).get("activities") or {}
    if d <= 0.5 or not acts:
        return {}
    t_all = sum(a["time_s"] for a in acts.values())

    def kj_m(names: frozenset[str] | None, key: str) -> float:
        rows = [a for n, a in acts.items() if names is None or n in names]
        return sum(r[key] for r in rows) / 1000.0 / d

    standing = frozenset(acts) - DRIVE - TURN - MOVING_BACK
    out = {
        "distance_m": d, "sim_s": t_all, "speed_mps": d / t_all if t_all else math.nan,
        "total_kj_m": sum(v for a in acts.values() for k, v in a.items() if k != "time_s")
        / 1000.0 / d,
        "limb_copper_drive_kj_m": kj_m(DRIVE, "limb_copper_j"),
        "limb_copper_back_kj_m": kj_m(MOVING_BACK, "limb_copper_j"),
        "limb_copper_turn_kj_m": kj_m(TURN, "limb_copper_j"),
        "limb_copper_stand_kj_m": kj_m(standing, "limb_copper_j"),
        "limb_mech_kj_m": kj_m(None, "limb_mech_pos_j") + kj_m(None, "limb_mech_neg_j"),
        "limb_mech_neg_kj_m": kj_m(None, "limb_mech_neg_j"),
        "wheel_kj_m": sum(kj_m(None, f"wheel_{t}_j") for t in ("copper", "mech_pos", "mech_neg")),
        "wheel_mech_neg_kj_m": kj_m(None, "wheel_mech_neg_j"),
        "steer_kj_m": sum(kj_m(None, f"steer_{t}_j") for t in ("copper", "mech_pos", "mech_neg")),
        "time_drive": sum(a["time_s"] for n, a in acts.items() if n in DRIVE) / t_all,
        "time_turn": sum(a["time_s"] for n, a in acts.items() if n in TURN) / t_all,
        "time_stand": sum(a["time_s"] for n, a in acts.items() if n in standing) / t_all,
        "hotel_kj_m": DEFAULT_SPEC.hotel_load_w * t_all / 1000.0 / d,
    }
    # Standing power: the limbs' holding copper per second of standing (or driving, if the
    # mission never stood long enough to tell), paid again for each plan of the paper.
    t_stand = sum(a["time_s"] for n, a in acts.items() if n in standing)
    src = standing if t_stand > 5.0 else DRIVE
    t_src = sum(a["time_s"] for n, a in acts.items() if n in src)
    hold_w = sum(a["limb_copper_j"] for n, a in acts.items() if n in src) / max(t_src, 1e-9)
    plans = max(1, int(result.get("n_plans") or 1))
    out["hold_w"] = hold_w
    for s in PAPER_PLAN_S:
        out[f"plan_stand_{int(s)}s_kj_m"] = hold_w * s * plans / 1000.0 / d
    return out


def _spread(xs: list[float]) -> dict[str, float]:
    xs = [x for x in xs if math.isfinite(x)]
    if not xs:
        return {"n": 0}
    return {"n": len(xs), "median": statistics.median(xs), "mean": statistics.fmean(xs),
            "min": min(xs), "max": max(xs)}


def summarize(trials: list[dict[str, Any]]) -> dict[str, Any]:
    cells: dict[str, list[dict[str, Any]]] = {}
    for t in trials:
        cells.setdefault(t["cell"], []).append(t)
    out: dict[str, Any] = {"cells": {}}
    per_rep: dict[str, dict[int, float]] = {}
    for cell, ts in sorted(cells.items()):
        rows = [(t, decompose(t["result"] or {})) for t in ts if t["state"] == "done"]
        rows = [(t, r) for t, r in rows if r]
        keys = list(rows[0][1]) if rows else []
        out["cells"][cell] = {
            "trials": len(ts), "scored": len(rows),
            "errors": sum(1 for t in ts if t["state"] != "done"),
            "completed": sum(1 for t in ts if (t["result"] or {}).get("status") == "completed"),
            **{k: _spread([r[k] for _, r in rows]) for k in keys}}
        per_rep[cell] = {t["replicate"]: r["total_kj_m"] for t, r in rows}
    out["ratios"] = _ratios(per_rep)
    return out


def _find(per_rep: dict[str, dict[int, float]], site: str, modes: int) -> dict[int, float]:
    for cell, v in per_rep.items():
        parts = cell.split(".")
        if parts[0] == site and f"m{modes}" in parts:
            return v
    return {}


BOOTSTRAP = 2000
"""Resamples of the 90 % bootstrap interval of a ratio of means (fixed seed: repeatable)."""


def _bootstrap(num: list[float], den: list[float]) -> list[float]:
    import numpy as np

    rng = np.random.default_rng(19)
    a, b = np.asarray(num), np.asarray(den)
    r = [a[rng.integers(0, len(a), len(a))].mean() / b[rng.integers(0, len(b), len(b))].mean()
         for _ in range(BOOTSTRAP)]
    return [float(np.percentile(r, 5)), float(np.percentile(r, 95))]


def _ratio(paper: float, num: dict[int, float], den: dict[int, float],
           paired: bool) -> dict[str, Any]:
    """Ratio of cell means and medians, its 90 % bootstrap interval and, for two cells of
    one site (trial k of both on the same seed, site and goal), the per-pair ratios."""
    out = {"paper": paper, "n_num": len(num), "n_den": len(den),
           "ratio_of_means": statistics.fmean(num.values()) / statistics.fmean(den.values()),
           "ratio_of_medians": statistics.median(num.values()) / statistics.median(den.values()),
           "bootstrap_90": _bootstrap(list(num.values()), list(den.values())),
           "paired": _spread([num[k] / den[k] for k in den if k in num]) if paired else {"n": 0}}
    return out


def _ratios(per_rep: dict[str, dict[int, float]]) -> dict[str, Any]:
    s1, s1m2, s2 = _find(per_rep, "site1", 1), _find(per_rep, "site1", 2), _find(per_rep, "site2", 1)
    out: dict[str, Any] = {}
    if s1 and s2:
        out["site2_over_site1"] = _ratio(PAPER["site2_over_site1"], s2, s1, paired=False)
    if s1 and s1m2:
        out["two_over_one_site1"] = _ratio(PAPER["two_over_one_site1"], s1m2, s1, paired=True)
    return out


def _print(summary: dict[str, Any]) -> None:
    show = ["total_kj_m", "limb_copper_drive_kj_m", "limb_copper_back_kj_m", "limb_copper_turn_kj_m",
            "limb_copper_stand_kj_m", "limb_mech_kj_m", "wheel_kj_m", "steer_kj_m",
            "speed_mps", "time_turn", "time_stand", "hold_w", "hotel_kj_m",
            "plan_stand_45s_kj_m", "plan_stand_120s_kj_m"]
    for cell, c in summary["cells"].items():
        print(f"\n{cell}: {c['scored']} of {c['trials']} scored, {c['completed']} completed, "
              f"{c['errors']} errors  (median [min, max])")
        for k in show:
            s = c.get(k) or {}
            if s.get("n"):
                print(f"  {k:26s} {s['median']:8.3f}  [{s['min']:.3f}, {s['max']:.3f}]")
    for name, r in summary["ratios"].items():
        p = r["paired"]
        paired = f"paired median {p['median']:.2f} [{p['min']:.2f}, {p['max']:.2f}] (n={p['n']})" \
            if p.get("n") else "unpaired"
        lo, hi = r["bootstrap_90"]
        print(f"\n{name} ({r['n_num']} / {r['n_den']} trials): ratio of means "
              f"{r['ratio_of_means']:.2f} (90 % bootstrap {lo:.2f}-{hi:.2f}), of medians "
              f"{r['ratio_of_medians']:.2f}, {paired}; paper {r['paper']:.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sources", nargs="+", type=Path, help="campaign folders or summary.json files")
    ap.add_argument("--json", type=Path, help="write the summary (docs/results/...) here")
    args = ap.parse_args(argv)
    trials = [t for src in args.sources for t in _trials(src)]
    summary = summarize(trials)
    _print(summary)
    if args.json is not None:
        commits = sorted({str(((t["result"] or {}).get("provenance") or {}).get("commit", "unknown"))
                          for t in trials})
        provs = [(t["result"] or {}).get("provenance") or {} for t in trials]
        last = max(provs, key=lambda p: str(p.get("date_utc", "")), default={})
        ratios = summary["ratios"]
        headline = {f"{k}_ratio_of_means": round(v["ratio_of_means"], 3) for k, v in ratios.items()}
        headline.update({f"{k}_paper": round(v["paper"], 3) for k, v in ratios.items()})
        for cell, c in summary["cells"].items():
            if (c.get("total_kj_m") or {}).get("n"):
                headline[f"{cell}_kj_per_m_median"] = round(c["total_kj_m"]["median"], 3)
        doc = {"bench": "energy_breakdown", "headline": headline,
               "seeds_kind": seeds_kind([int(t["seed"]) for t in trials]),
               "provenance": {**last, "commits": commits,
                              "dirty": any(bool(p.get("dirty")) for p in provs),
                              "command": "scripts/energy_breakdown.py " +
                              " ".join(s.name for s in args.sources)},
               **summary}
        args.json.write_text(json.dumps(doc, indent=1, default=str) + "\n")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
