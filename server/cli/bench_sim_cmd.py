"""``rover bench sim``: real-time factor of the PyBullet rover (JSON on stdout).

Drives the rover (active suspension, 0.1 m/s) on a generated site with the LiDAR at its
10 Hz rate and reports the real-time factor = simulated time / wall time of the drive
loop (world set-up reported apart as setup_s), median of --repeat runs, plus the same
without the LiDAR and the process CPU-time factor (less sensitive to other jobs on a
shared machine).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers


def register(subparsers: argparse._SubParsersAction) -> None:
    group = bench_subparsers(subparsers)
    p = group.add_parser("sim", help="real-time factor of the simulated rover")
    p.add_argument("--site", type=int, default=2, choices=(1, 2, 3))
    p.add_argument("--size", type=float, default=40.0, help="site side length (m)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, default=20.0, help="sim time per run (s)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--mode", choices=("passive", "active"), default="active")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_bench)


def _one(site: Any, args: argparse.Namespace, lidar: bool) -> dict[str, float]:
    from server.sim.drive import run_drive  # pybullet and open3d: only when this runs

    r = run_drive(site, args.mode, args.seconds, 0.1, seed=args.seed, lidar=lidar)
    return {"rtf": r.rtf, "cpu_rtf": r.cpu_rtf, "sim_s": r.sim_s, "wall_s": r.wall_s,
            "setup_s": r.setup_s, "distance_m": r.distance_m}


def _bench(args: argparse.Namespace) -> int:
    # the site generator (open3d, trimesh): only when this runs
    from server.sim.sites import generate_site

    t0 = time.perf_counter()
    site = generate_site(args.site, args.seed, args.size)
    gen_s = time.perf_counter() - t0
    runs: dict[str, list[dict[str, float]]] = {"lidar": [], "no_lidar": []}
    for _ in range(max(1, args.repeat)):
        runs["lidar"].append(_one(site, args, True))
        runs["no_lidar"].append(_one(site, args, False))
    out: dict[str, Any] = {
        "bench": "sim", "site": args.site, "size_m": args.size, "seed": args.seed,
        "mode": args.mode, "seconds": args.seconds, "repeat": args.repeat,
        "n_triangles": int(len(site.triangles)), "site_generation_s": gen_s,
        "physics_hz": 240, "lidar_hz": 10,
    }
    for key, rs in runs.items():
        out[key] = {
            "rtf_median": statistics.median(r["rtf"] for r in rs),
            "cpu_rtf_median": statistics.median(r["cpu_rtf"] for r in rs),
            "runs": rs,
        }
    out["rtf"] = out["lidar"]["rtf_median"]
    out["provenance"] = provenance(getattr(args, "command_line", None))
    print(json.dumps(out, indent=2))
    return 0
