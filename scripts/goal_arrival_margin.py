"""Where a campaign's "goal missed" failures end: how far outside the goal tolerance, and
with how much localization error.

    PYTHONPATH=. python scripts/goal_arrival_margin.py runs/table1_s10 [--json OUT]

A trial fails "goal_missed" when the navigator reached its goal on its estimate but the
true pose ended outside the goal tolerance (``server/mission/record.py``). This script lists
those trials with the true distance to the goal at the end and the estimate's error there,
and counts the ones that missed by at most ``--edge-m`` with at most ``--loc-m`` of estimate
error: misses decided at the tolerance's edge, not by localization. Found on table1 at
8e11738 (session 10): the navigator stopped as soon as its estimate was within the
tolerance itself, so those trials were coin flips; the fix is ``NavigatorParams.arrival_radius_m``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

from server.campaign.store import CampaignStore


def misses(run: Path) -> tuple[int, list[dict[str, Any]]]:
    """(trials in the store, one row per goal-missed trial)."""
    rows: list[dict[str, Any]] = []
    with CampaignStore(run) as store:
        recs = [r for r in store.records() if r.state == "done" and r.result]
    for r in recs:
        res = r.result or {}
        if res.get("failure_class") != "goal_missed":
            continue
        rows.append({"trial": r.trial.trial_id, "seed": r.trial.seed,
                     "truth_to_goal_m": res.get("goal_error_truth_m"),
                     "estimate_error_m": res.get("estimate_error_at_goal_m"),
                     "tolerance_m": res.get("goal_tolerance_m")})
    return len(recs), rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a campaign output folder (campaign.sqlite)")
    ap.add_argument("--edge-m", type=float, default=0.03,
                    help="a miss by at most this beyond the tolerance is at its edge (m)")
    ap.add_argument("--loc-m", type=float, default=0.05,
                    help="... when the estimate's error at the end is at most this (m)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    if not (args.run / "campaign.sqlite").is_file():
        print(f"error: no campaign.sqlite in {args.run}: pass a `rover campaign run --out` folder",
              file=sys.stderr)
        return 2
    n, rows = misses(args.run)
    edge = [x for x in rows
            if x["truth_to_goal_m"] is not None and x["estimate_error_m"] is not None
            and x["truth_to_goal_m"] - x["tolerance_m"] <= args.edge_m
            and x["estimate_error_m"] <= args.loc_m]
    for x in rows:
        print(f"{x['trial']:34s} truth to goal {x['truth_to_goal_m']:.3f} m "
              f"(tolerance {x['tolerance_m']:g}), estimate error {x['estimate_error_m']:.3f} m")
    over = [x["truth_to_goal_m"] - x["tolerance_m"] for x in edge]
    summary = {"trials": n, "goal_missed": len(rows), "at_the_edge": len(edge),
               "edge_m": args.edge_m, "loc_m": args.loc_m,
               "median_miss_beyond_tolerance_m": statistics.median(over) if over else None}
    print(json.dumps(summary))
    if args.json is not None:
        args.json.write_text(json.dumps({**summary, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
