"""Pool ``rover bench planner --rows --json`` results of several runs (seeds, planners).

Run from the repository root:

    python scripts/planner_eval_summary.py RESULT.json [RESULT.json ...]

Each file is one run's JSON (with ``--rows``). Rows are pooled per planner over all files
(a query is identified by its run's seed, map and index), then summarised as the benchmark
does (``benchmark.summarize``: unsolved queries count as not reached) per site and over all
sites, with the cost ratios to the best cost any pooled planner found and the paired
ABIT* / BIT* motions to the first solution (``benchmark.quality_and_pairs``). One JSON
object on stdout.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    from server.autonomy.planner.benchmark import quality_and_pairs, summarize

    rows = []
    seeds = []
    for name in sys.argv[1:]:
        run = json.loads(Path(name).read_text())
        seeds.append(run["seed"])
        for r in run["rows"]:
            rows.append({**r, "map": f"{r['map']}/seed{run['seed']}", "site": r["map"]})
    planners = sorted({r["planner"] for r in rows})
    out = {"files": sys.argv[1:], "seeds": sorted(set(seeds)), "all": summarize(rows, planners)}
    for site in sorted({r["site"] for r in rows}):
        out[site] = summarize([r for r in rows if r["site"] == site], planners)
    out.update(quality_and_pairs(rows, planners))
    print(json.dumps(out, indent=1), flush=True)
    os._exit(0)  # the planner package loads OMPL, which can crash at interpreter exit


if __name__ == "__main__":
    main()
