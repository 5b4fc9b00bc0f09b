"""Why does local-only navigation turn about as much as global? (issue 19, item 5)

The paper's site 1: two local-only trials turned 57.35 m of rotational distance over 34.5 m,
against 1.28-1.36 m over ~33 m with the global map: a ratio of ~40. Its explanation: with only
the onboard LiDAR DEM the planner sees a few metres ahead, so the executed paths are many
short plans, each begun by a turn on the spot (the path tracker's steer state).

This script reads campaign trials (each folder's ``campaign.sqlite``) and compares, per
map kind (global / local cells of the same site), the quantities that mechanism acts
through: rotational distance per metre, plans and replans (by reason) per metre, the time
spent turning on the spot (the ``steer`` activity of ``energy_breakdown``) and rotational
distance per plan. With trials paired by replicate (same seed, site and goal in both cells)
it prints the local / global ratio of rotational distance with its spread.

Usage:
    PYTHONPATH=. python scripts/local_vs_global.py runs/local19 [--json docs/results/local19.json]
    PYTHONPATH=. python scripts/local_vs_global.py runs/g/summary.json runs/l/summary.json
    (docs/campaigns/local19.yaml: 6 + 6 site-1 trials, table1's settings)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from server.autonomy.seeds import seeds_kind
from server.campaign.store import CampaignStore

PAPER_ROT_RATIO = 57.35 / ((1.28 + 1.36) / 2)
"""The paper's site-1 rotational distance, local-only over global (Table I)."""


def trial_numbers(result: dict[str, Any]) -> dict[str, float]:
    """Turning per metre and per plan of one mission result."""
    d = max(float(result.get("distance_m") or 0.0), 1e-9)
    rot = float(result.get("rot_distance_m") or 0.0)
    plans = result.get("plan_events") or []
    reasons = Counter(str(p.get("reason")) for p in plans)
    acts = (result.get("energy_breakdown") or {}).get("activities") or {}
    turn_s = float((acts.get("steer") or {}).get("time_s", float("nan")))
    n = max(len(plans), 1)
    return {"distance_m": d, "rot_distance_m": rot, "rot_per_m": rot / d,
            "plans": float(len(plans)), "plans_per_10m": 10.0 * len(plans) / d,
            "rot_per_plan_m": rot / n, "turn_s": turn_s, "turn_s_per_m": turn_s / d,
            **{f"plans_{k}": float(v) for k, v in reasons.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path,
                    help="campaign output folders, or summary.json files of single missions")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    by_kind: dict[str, dict[int, dict[str, float]]] = {}
    seeds: list[int] = []
    provs: list[dict[str, Any]] = []
    for run in args.runs:
        if run.is_file():  # a `rover mission run --out DIR` summary.json: replicate 0
            d = json.loads(run.read_text())
            cfg = d.get("config") or {}
            by_kind.setdefault(str(cfg.get("map_kind")), {})[0] = trial_numbers(d)
            seeds.append(int(cfg.get("seed", 0)))
            provs.append(d.get("provenance") or {})
            continue
        with CampaignStore(run) as store:
            for r in store.records():
                if r.state != "done" or not r.result:
                    continue
                by_kind.setdefault(r.trial.map_kind, {})[r.trial.replicate] = trial_numbers(r.result)
                seeds.append(r.trial.seed)
                provs.append(r.result.get("provenance") or {})
    out: dict[str, Any] = {"cells": {}}
    for kind, reps in sorted(by_kind.items()):
        keys = sorted({k for v in reps.values() for k in v})
        out["cells"][kind] = {k: statistics.median([v[k] for v in reps.values() if k in v])
                              for k in keys}
        out["cells"][kind]["trials"] = len(reps)
        print(f"{kind}: {len(reps)} trials (medians)")
        for k in keys:
            print(f"  {k:22s} {out['cells'][kind][k]:.3f}")
    g, loc = by_kind.get("global", {}), by_kind.get("local", {})
    pairs = [loc[k]["rot_distance_m"] / g[k]["rot_distance_m"] for k in g
             if k in loc and g[k]["rot_distance_m"] > 0]
    if pairs:
        out["rot_ratio_local_over_global"] = {
            "paired_median": statistics.median(pairs), "min": min(pairs), "max": max(pairs),
            "n": len(pairs), "paper": PAPER_ROT_RATIO}
        print(f"\nrotational distance local / global: paired median {statistics.median(pairs):.2f} "
              f"[{min(pairs):.2f}, {max(pairs):.2f}] (n={len(pairs)}); paper {PAPER_ROT_RATIO:.1f}")
    if args.json is not None:
        last = max(provs, key=lambda p: str(p.get("date_utc", "")), default={})
        doc = {"bench": "local_vs_global", "seeds_kind": seeds_kind(seeds),
               "headline": {"rot_ratio_paired_median":
                            (out.get("rot_ratio_local_over_global") or {}).get("paired_median"),
                            "paper": PAPER_ROT_RATIO},
               "provenance": {**last, "commits": sorted({str(p.get("commit")) for p in provs}),
                              "dirty": any(bool(p.get("dirty")) for p in provs),
                              "command": "scripts/local_vs_global.py " +
                              " ".join(r.name for r in args.runs)}, **out}
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
