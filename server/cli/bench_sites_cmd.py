"""``rover bench sites``: wall time and size of procedural site generation (JSON on stdout)."""

from __future__ import annotations

import argparse
import json
import statistics
import time

import psutil

from server.autonomy.errors import InvalidInput
from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers


def register(subparsers: argparse._SubParsersAction) -> None:
    p = bench_subparsers(subparsers).add_parser("sites", help="time generate_site for sites 1-3")
    p.add_argument("--size", type=float, default=100.0, help="site side in metres (default 100)")
    p.add_argument("--resolution", type=float, default=0.05, help="node spacing in metres")
    p.add_argument("--runs", type=int, default=3, help="runs per site; the median is reported")
    p.add_argument("--sites", type=int, nargs="+", default=[1, 2, 3], help="site ids to time")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    # the site generator (open3d, trimesh): only when this runs
    from server.sim.sites import generate_site

    if args.runs < 1:
        raise InvalidInput(f"--runs must be >= 1, got {args.runs}")
    proc = psutil.Process()
    out: dict[str, object] = {"size_m": args.size, "resolution_m": args.resolution, "runs": args.runs,
                              "load_avg_1min": round(psutil.getloadavg()[0], 2)}
    for sid in args.sites:
        walls, cpus = [], []
        site = None
        for _ in range(args.runs):
            t0, c0 = time.perf_counter(), time.process_time()
            site = generate_site(sid, seed=args.seed, size_m=args.size, resolution_m=args.resolution)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        assert site is not None
        out[f"site{sid}"] = {
            "wall_s_median": round(statistics.median(walls), 3),
            "wall_s_all": [round(w, 3) for w in walls],
            "cpu_s_median": round(statistics.median(cpus), 3),
            "stages_s_last": site.stats["timings_s"],
            "n_vertices": len(site.vertices),
            "n_triangles": len(site.triangles),
            "overhang_count": site.stats["overhang_count"],
            "mesh_sha256": site.stats["mesh_sha256"],
        }
    out["peak_rss_mb"] = round(proc.memory_info().rss / 2**20, 1)
    out["provenance"] = provenance(getattr(args, "command_line", None))
    print(json.dumps(out, indent=2))
    return 0
