"""Diagnose drawn goals: which of a campaign's drawn goals connect to their start, and the cost.

Run from the repository root:

    python scripts/goal_connectivity.py --spec table1 [--site site2] [--trials 4] [--json]

For the first ``--trials`` replicates of each site of the spec (recovery ON cells only, one
per (site, goal count)), draws the goals as the campaign does (``mission_trial.goal_draw``)
and prints, per trial: the seed, the accepted goals, the redraws, why each rejected draw was
rejected, and the check's wall time. The first draw is what the campaign drove before the
check existed: a rejected first draw is a trial that would have driven toward an
unconnected goal.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from server.campaign.mission_trial import goal_draw  # noqa: E402
from server.campaign.spec_loader import load_spec  # noqa: E402
from server.campaign.trials import expand_trials  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="table1")
    ap.add_argument("--site", default=None, help="only this site name")
    ap.add_argument("--trials", type=int, default=4, help="replicates per (site, goal count)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    seen: dict[tuple[str, str], int] = {}
    rows = []
    for t in expand_trials(load_spec(args.spec)):
        key = (t.site_name, t.goal_count)
        if (args.site and t.site_name != args.site) or t.leg_m is None:
            continue
        if seen.get(key, 0) >= args.trials or any(
                r["seed"] == t.seed and r["goal_count"] == t.goal_count for r in rows):
            continue
        seen[key] = seen.get(key, 0) + 1
        t0 = time.perf_counter()
        draw = goal_draw(t)
        rows.append({"trial": t.trial_id, "site": t.site_name, "seed": t.seed,
                     "goal_count": t.goal_count, **draw.to_dict(),
                     "wall_s": round(time.perf_counter() - t0, 2)})
        r = rows[-1]
        if not args.json:
            print(f"{r['trial']:32s} seed {r['seed']:10d} redraws {r['redraws']:2d} "
                  f"check {r['check_s']:6.1f} s (with map load {r['wall_s']:.1f} s) "
                  f"goals {r['goals']}")
            for rej in r["rejected"]:
                print(f"    rejected {rej['goals']}: leg {rej['leg']}, {rej['reason']}")
    if args.json:
        print(json.dumps({"spec": args.spec, "trials": rows,
                          "first_draw_rejected": sum(r["redraws"] > 0 for r in rows)}, indent=2))
    else:
        print(f"{sum(r['redraws'] > 0 for r in rows)} of {len(rows)} first draws rejected")
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # ompl can crash at interpreter exit after planning
