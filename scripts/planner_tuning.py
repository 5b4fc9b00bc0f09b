"""Try OMPL settings of one planner on tuning queries (tuning seeds only, never evaluation).

Run from the repository root:

    python scripts/planner_tuning.py --sites 2,3 --seed 0 --queries 8 --time 10 \\
        --variants '[{}, {"SamplesPerBatch": 50}]' [--query-file q.json]

Queries are picked like ``rover bench planner`` (8-25 m, connected in the feasibility graph)
from a tuning seed (``seeds.seed_kind`` must say "tuning"); each variant (OMPL setter
suffixes and values, ``LegProblem.make_planner``) plans every query once. One JSON line per
variant: solved, median first solution (unsolved = not reached) and median motions checked.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sites", default="2,3")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--queries", type=int, default=8)
    ap.add_argument("--time", type=float, default=10.0)
    ap.add_argument("--planner", default="abitstar")
    ap.add_argument("--variants", default="[{}]")
    ap.add_argument("--query-file", default=None)
    args = ap.parse_args()

    from server.autonomy.planner import Planner
    from server.autonomy.planner.benchmark import Query, pick_queries
    from server.autonomy.seeds import seed_kind
    from server.sim.site_map import load_or_build_site_map

    if seed_kind(args.seed) != "tuning":
        print(f"seed {args.seed} is an evaluation seed; tune on tuning seeds only", file=sys.stderr)
        os._exit(2)
    maps = {f"site{s}": load_or_build_site_map(int(s), seed=args.seed, size_m=40.0)
            for s in args.sites.split(",") if s}
    qfile = Path(args.query_file) if args.query_file else None
    if qfile is not None and qfile.exists():
        queries = [Query(q["map"], tuple(q["start"]), tuple(q["goal"])) for q in json.loads(qfile.read_text())]
    else:
        queries = []
        for key, tmap in maps.items():
            queries += pick_queries(Planner(tmap), key, args.queries, seed=args.seed * 1000 + int(key[4:]),
                                    min_dist_m=8.0, max_dist_m=25.0)
        if qfile is not None:
            qfile.write_text(json.dumps([{"map": q.map_name, "start": q.start, "goal": q.goal} for q in queries]))
    for variant in json.loads(args.variants):
        planners = {k: Planner(m, planner_settings={args.planner: variant}) for k, m in maps.items()}
        firsts, motions, solved = [], [], 0
        for i, q in enumerate(queries):
            path = planners[q.map_name].plan(q.start, [q.goal], planner=args.planner, time_s=args.time,
                                             seed=args.seed + i)
            ok = path.status == "exact"
            solved += ok
            firsts.append(path.first_solution_s if ok and path.first_solution_s is not None else float("inf"))
            motions.append(path.counters.get("motions_checked", 0))
        med = statistics.median(firsts)
        print(json.dumps({"variant": variant, "solved": solved, "queries": len(queries),
                          "median_first_solution_s": med if med != float("inf") else None,
                          "firsts": [round(f, 2) if f != float("inf") else None for f in firsts],
                          "median_motions_checked": statistics.median(motions)}), flush=True)
    os._exit(0)


if __name__ == "__main__":
    main()
