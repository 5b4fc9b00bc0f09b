"""Where does a mission's memory go? RSS and tracemalloc growth over one simulated mission.

    PYTHONPATH=. python scripts/profile_mission_memory.py --site 1 --max-sim 300 [--seed 0]
        [--localizer slam] [--at 60] [--top 25] [--no-tracemalloc]

Runs ``run_mission`` in this process. At sim time ``--at`` (s) it takes a tracemalloc
snapshot and at the end another; it prints the RSS every 30 s of sim and the ``--top``
source lines whose Python allocations grew most between the two snapshots. tracemalloc sees
only Python-level allocations (numpy buffers included); growth in C++ libraries (open3d,
small_gicp, pybullet) shows up in the RSS but not in the line list: compare the two.
tracemalloc slows the loop ~2x; ``--no-tracemalloc`` reports the RSS alone.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tracemalloc
from typing import Any

import psutil


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--localizer", default="slam")
    ap.add_argument("--max-sim", type=float, default=300.0)
    ap.add_argument("--goal", action="append", default=None, metavar="X,Y")
    ap.add_argument("--at", type=float, default=60.0, help="sim time of the first snapshot (s)")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--no-tracemalloc", action="store_true")
    args = ap.parse_args(argv)

    from server.mission import MissionConfig, run_mission
    from server.sim.mission_world import open_sim_world

    proc = psutil.Process()
    use_tm = not args.no_tracemalloc
    if use_tm:
        tracemalloc.start(4)
    state: dict[str, Any] = {"first": None, "next_rss": 0.0, "rss": []}

    def on_tele(tele: Any) -> None:
        t = float(tele.t_s)
        if t >= state["next_rss"]:
            state["next_rss"] = t + 30.0
            rss = proc.memory_info().rss / 2**20
            traced = tracemalloc.get_traced_memory()[0] / 2**20 if use_tm else None
            state["rss"].append({"sim_s": round(t, 1), "rss_mb": round(rss, 1),
                                 "traced_mb": None if traced is None else round(traced, 1)})
            print(f"sim {t:7.1f} s  rss {rss:7.1f} MB"
                  + (f"  traced {traced:7.1f} MB" if traced is not None else ""),
                  file=sys.stderr, flush=True)
        if use_tm and state["first"] is None and t >= args.at:
            state["first"] = tracemalloc.take_snapshot()

    goals = None
    if args.goal:
        goals = [tuple(float(v) for v in g.split(",")) for g in args.goal]
    cfg = MissionConfig(site_id=args.site, seed=args.seed, localizer=args.localizer,
                        max_sim_s=args.max_sim, goals=goals)  # type: ignore[arg-type]
    w0 = time.perf_counter()
    res = run_mission(cfg, open_sim_world, on_telemetry=on_tele)
    wall = time.perf_counter() - w0
    out: dict[str, Any] = {"status": res.status, "sim_s": res.metrics.get("sim_s"),
                           "wall_s": wall, "rss": state["rss"]}
    if use_tm and state["first"] is not None:
        last = tracemalloc.take_snapshot()
        stats = last.compare_to(state["first"], "traceback")
        top = []
        for st in stats[: args.top]:
            top.append({"size_diff_kb": round(st.size_diff / 1024, 1),
                        "count_diff": st.count_diff,
                        "where": [f"{f.filename}:{f.lineno}" for f in st.traceback]})
        out["growth_top"] = top
    print(json.dumps(out, indent=2), flush=True)
    return 0


if __name__ == "__main__":
    import os

    code = main()
    sys.stderr.flush()
    os._exit(code)  # a process that planned (ompl) can crash at interpreter exit
