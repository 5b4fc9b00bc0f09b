"""``rover bench planner`` and ``rover bench settle`` (JSON on stdout).

- planner: N feasible queries per site (start/goal 15-25 m apart, connected in a coarse
  traversability graph of settled poses and valid motions) from the seed, each planned by
  every planner for --time seconds under the same checkers (--workers N: N processes).
- settle: batched settling throughput (poses/s) on a site map, median of --repeat runs,
  for one big batch and for motion-sized batches (100 and 20 poses); ``--reference`` times
  the numpy reference settle instead of the compiled one.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from server.autonomy.planner_names import PLANNER_NAMES
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.seeds import seeds_kind
from server.autonomy.settle import Settler
from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers


def register(subparsers: argparse._SubParsersAction) -> None:
    group = bench_subparsers(subparsers)
    p = group.add_parser("planner", help="planners on feasible site queries (success, times, costs)")
    p.add_argument("--sites", default="1,2,3", help="comma-separated site ids (default 1,2,3)")
    p.add_argument("--queries", type=int, default=20, help="queries per site (default 20)")
    p.add_argument("--seed", type=int, default=0, help="site, query and planner seed")
    p.add_argument("--time", type=float, default=10.0, help="planning time per query (s)")
    p.add_argument("--min-dist", type=float, default=15.0, help="shortest start-goal distance (m)")
    p.add_argument("--max-dist", type=float, default=25.0, help="longest start-goal distance (m)")
    p.add_argument("--size", type=float, default=40.0, help="site size (m)")
    p.add_argument("--planners", default=",".join(PLANNER_NAMES), help="comma-separated names")
    p.add_argument("--modes", type=int, default=2, choices=(1, 2))
    p.add_argument("--workers", type=int, default=1,
                   help="plan in N worker processes (default 1: in this process)")
    p.add_argument("--query-file", default=None,
                   help="JSON file of the picked queries: read if it exists, else written (saves "
                        "rebuilding the feasibility graphs when a benchmark is split into runs)")
    p.add_argument("--rows", action="store_true", help="include per-query rows in the JSON")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_planner)
    s = group.add_parser("settle", help="batched settling throughput (poses/s)")
    s.add_argument("--site", type=int, default=2, choices=(1, 2, 3))
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--size", type=float, default=40.0)
    s.add_argument("--poses", type=int, default=20000, help="poses per big batch")
    s.add_argument("--repeat", type=int, default=3)
    s.add_argument("--reference", action="store_true",
                   help="time Settler.settle_reference (numpy, the reference) instead of settle")
    s.add_argument("--json", action="store_true", help="(output is always JSON)")
    s.set_defaults(func=_settle)


def _planner(args: argparse.Namespace) -> int:
    # ompl (the planners) and the simulator's map builder (open3d): only for this command
    from server.autonomy.planner import Planner
    from server.autonomy.planner.bench_pool import run_in_workers
    from server.autonomy.planner.benchmark import (
        Query,
        pick_queries,
        quality_and_pairs,
        run_planner_benchmark,
        summarize,
    )
    from server.sim.site_map import load_or_build_site_map

    sites = [int(v) for v in args.sites.split(",") if v]
    names = [v for v in args.planners.split(",") if v]
    planners: dict[str, Any] = {}
    map_dirs: dict[str, str] = {}
    queries: list[Query] = []
    qfile = Path(args.query_file) if args.query_file else None
    stored = json.loads(qfile.read_text()) if qfile is not None and qfile.exists() else None
    t0 = time.perf_counter()
    for sid in sites:
        tmap = load_or_build_site_map(sid, seed=args.seed, size_m=args.size)
        key = f"site{sid}"
        map_dirs[key] = str(tmap.metadata["cache_dir"])
        if stored is not None and key in stored["queries"]:
            queries += [Query(key, tuple(q["start"]), tuple(q["goal"])) for q in stored["queries"][key]]
            continue
        planners[key] = Planner(tmap)
        queries += pick_queries(planners[key], key, args.queries, seed=args.seed * 1000 + sid, modes=args.modes,
                                min_dist_m=args.min_dist, max_dist_m=args.max_dist)
    pick_s = time.perf_counter() - t0
    if qfile is not None and stored is None:
        by_site: dict[str, list[dict[str, Any]]] = {}
        for q in queries:
            by_site.setdefault(q.map_name, []).append({"start": q.start, "goal": q.goal})
        qfile.write_text(json.dumps({"seed": args.seed, "modes": args.modes, "queries": by_site}, indent=1))

    def progress(row: dict[str, Any]) -> None:
        print(f"{row['planner']:>10} {row['map']} q{row['query']:02d} ok={row['success']} "
              f"first={row['first_solution_s']} motions={row['motions_checked']}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    if args.workers > 1:
        rows = run_in_workers(map_dirs, queries, names, args.time, args.seed, args.modes, args.workers, progress)
        summary = summarize(rows, names)
    else:
        for key in map_dirs:
            if key not in planners:
                planners[key] = Planner(load_or_build_site_map(int(key[4:]), seed=args.seed, size_m=args.size))
        out = run_planner_benchmark(planners, queries, names, args.time, args.seed, args.modes, progress)
        rows, summary = out["rows"], out["planners"]
    result: dict[str, Any] = {
        "bench": "planner", "sites": sites, "queries_per_site": args.queries, "seed": args.seed,
        "time_s": args.time, "size_m": args.size, "modes": args.modes, "workers": args.workers,
        "min_dist_m": args.min_dist, "max_dist_m": args.max_dist,
        "query_pick_s": pick_s, "planners": summary, "wall_s": time.perf_counter() - t0,
        **quality_and_pairs(rows, names),
        "seeds_kind": seeds_kind([args.seed]),
        "provenance": provenance(getattr(args, "command_line", None)),
    }
    if args.rows:
        result["rows"] = rows
    print(json.dumps(result, indent=2))
    return 0


def _settle(args: argparse.Namespace) -> int:
    # the simulator's map builder (open3d, trimesh): only for this command
    from server.sim.site_map import load_or_build_site_map

    tmap = load_or_build_site_map(args.site, seed=args.seed, size_m=args.size)
    t0 = time.perf_counter()
    settler = Settler(tmap, DEFAULT_SPEC)
    setup_s = time.perf_counter() - t0
    rng = np.random.default_rng(args.seed)
    (x0, y0), (x1, y1) = (settler.lookup.bounds_min[:2] + 1.0), (settler.lookup.bounds_max[:2] - 1.0)
    n = int(args.poses)
    run = settler.settle_reference if args.reference else settler.settle
    run(np.zeros(1), np.zeros(1), np.zeros(1))  # compile (or load) the kernel first
    big, small, tiny = [], [], []
    ok_frac = 0.0
    for _ in range(args.repeat):
        x, y, a = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(-np.pi, np.pi, n)
        t = time.perf_counter()
        res = run(x, y, a)
        big.append(n / (time.perf_counter() - t))
        ok_frac = float(res.ok.mean())
        t = time.perf_counter()
        for k in range(0, 2000, 100):
            run(x[k:k + 100], y[k:k + 100], a[k:k + 100])
        small.append(2000 / (time.perf_counter() - t))
        t = time.perf_counter()
        for k in range(0, 2000, 20):  # one 1 m motion at 5 cm steps
            run(x[k:k + 20], y[k:k + 20], a[k:k + 20])
        tiny.append(2000 / (time.perf_counter() - t))
    print(json.dumps({
        "bench": "settle", "settle": "reference" if args.reference else "compiled", "site": args.site, "seed": args.seed, "size_m": args.size,
        "poses_per_batch": n, "repeat": args.repeat, "settler_setup_s": setup_s,
        "poses_per_s_batched": statistics.median(big),
        "poses_per_s_batches_of_100": statistics.median(small),
        "poses_per_s_batches_of_20": statistics.median(tiny),
        "ok_fraction": ok_frac, "runs_poses_per_s": big,
        "seeds_kind": seeds_kind([args.seed]),
        "provenance": provenance(getattr(args, "command_line", None)),
    }, indent=2))
    return 0
