"""``rover bench map``: survey + ESDF wall time and peak RSS, the planner's layers, query rates.

The planner's per-map layers (the stand layer, ``stand_layer_*``; the lattice graph for the
default plan options, ``lattice_graph_*``) are built after the map in the same process; the
``planner_layers_*_over_map`` ratios are their CPU time and peak RSS against the map build's.

The map is built in a fresh (spawned) child process that reads the site mesh, so its peak RSS
(``ru_maxrss``) covers the survey and the ESDF only, not the site generator. JSON on stdout.
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from server.autonomy.errors import EuropaNavError
from server.autonomy.mode_policy import DEFAULT_MODES, DEFAULT_SINGLE_MODE
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.campaign.provenance import provenance
from server.childproc import Channel, run_in_child
from server.cli.bench import bench_subparsers
from server.sim.site import Site

CHILD_LIMIT_S = 6 * 3600.0
"""Longest the measured map build may take (s) before its process is killed."""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = bench_subparsers(subparsers).add_parser(
        "map", help="survey + ESDF wall time / peak RSS and distance queries/s"
    )
    p.add_argument("--site", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=float, default=40.0)
    p.add_argument("--resolution", type=float, default=0.05)
    p.add_argument("--queries", type=int, default=2_000_000, help="points per query batch")
    p.add_argument("--json", action="store_true", help="JSON output (always JSON)")
    p.set_defaults(func=_run)


def _query_rates(tmap: Any, n: int, seed: int) -> dict[str, float]:
    """Median (of 3) million queries/s of distance/gradient/observed (wall and per CPU-second),
    on points uniform in the map box and on points within 0.5 m of the surface."""
    rng = np.random.default_rng(seed)
    uniform = rng.uniform(tmap.bounds_min, tmap.bounds_max, (n, 3))
    base = tmap.surface_points[rng.integers(0, len(tmap.surface_points), n)]
    near = base + rng.uniform(-0.5, 0.5, (n, 3)) * [1.0, 1.0, 0.5] + [0.0, 0.0, 0.25]
    near = near[np.argsort(base[:, 0] // 2.0 * 1e4 + base[:, 1] // 2.0, kind="stable")]
    out: dict[str, float] = {}
    for name, pts in (("uniform", uniform), ("near_surface", near)):
        for q in ("distance", "gradient", "observed"):
            fn = getattr(tmap, q)
            times, cpu = [], []
            for _ in range(3):
                t0, c0 = time.perf_counter(), time.process_time()
                fn(pts)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            out[f"{q}_{name}_mqps"] = n / sorted(times)[1] / 1e6
            # Per CPU-second of this process (all threads): load-independent.
            out[f"{q}_{name}_mq_per_cpu_s"] = n / sorted(cpu)[1] / 1e6
    return out


def _child(channel: Channel, mesh_path: str, args: dict[str, Any]) -> dict[str, Any]:
    """The measured process: build the map, time its queries, return the numbers."""
    # the simulator's map builder (open3d, trimesh): in the measured child only
    from server.sim.site_map import build_site_map, site_map_summary

    with np.load(mesh_path) as z:
        site = Site(args["site"], args["seed"], args["size"], z["vertices"], z["triangles"])
    build = build_site_map(site, resolution_m=args["resolution"])
    rss_map = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    result: dict[str, Any] = {
        **build.timings_s,
        "survey_plus_esdf_s": build.timings_s["map_s"],
        "peak_rss_mb": rss_map,
        "stations": build.stations,
        "rays_cast": build.rays_cast,
        "returns": build.returns,
        **site_map_summary(build.tmap),
    }
    result.update(_stand_layer_cost(build.tmap))
    result.update(_lattice_graph_cost(build.tmap, result))
    result.update(_query_rates(build.tmap, args["queries"], args["seed"]))
    return result  # the child then ends with os._exit: open3d can crash at interpreter exit


def _stand_layer_cost(tmap: Any) -> dict[str, Any]:
    """Time and memory of the planner's per-map stand layer, after the map is built."""
    # the planner and the compiled settle (numba, ompl): in the measured child only
    from server.autonomy.planner.stand_layer import build_stand_layer
    from server.autonomy.settle import Settler

    t0 = time.perf_counter()
    settler = Settler(tmap, DEFAULT_SPEC)
    setup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    settler.settle(np.zeros(1), np.zeros(1), np.zeros(1))  # load (or compile) the settle kernel
    kernel_s = time.perf_counter() - t0
    c0 = time.process_time()
    layer = build_stand_layer(settler)
    layer_cpu_s = time.process_time() - c0
    return {
        "settler_setup_s": setup_s, "settle_kernel_load_s": kernel_s,
        "stand_layer_s": layer.build_s, "stand_layer_cpu_s": layer_cpu_s, "stand_layer_poses": int(layer.reason.size),
        "stand_layer_bytes": layer.nbytes,
        "stand_layer_standable_fraction": float(layer.stand_mask().mean()),
        "peak_rss_with_layer_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def _lattice_graph_cost(tmap: Any, result: dict[str, Any]) -> dict[str, Any]:
    """Time, size and memory of the map's lattice graph for the default plan options (built
    once per map and stored with it, ``planner.map_layers``), and the planner layers' share
    of the map build (stand layer + graph CPU over the map's CPU; peak RSS over the map's)."""
    # the planner and the compiled motion check (numba, ompl): in the measured child only
    from server.autonomy.planner.lattice_seed import LatticeConfig
    from server.autonomy.planner.map_layers import map_bounds
    from server.autonomy.planner.motion import MotionChecker
    from server.autonomy.planner.sampler import StateValidity
    from server.autonomy.planner.traversability import build_traversability_graph
    from server.autonomy.settle import Settler

    settler = Settler(tmap, DEFAULT_SPEC)
    validity = StateValidity(settler, DEFAULT_MODES, single_mode=DEFAULT_SINGLE_MODE)
    checker = MotionChecker(settler, DEFAULT_MODES, single_mode=DEFAULT_SINGLE_MODE)
    checker.check_batch(np.zeros((1, 3)), np.zeros((1, 3)))  # load (or compile) the motion kernel
    checker.motions_checked = 0
    t0, c0 = time.perf_counter(), time.process_time()
    graph = build_traversability_graph(validity, checker, map_bounds(settler), LatticeConfig().graph)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    adj = graph.adjacency
    nbytes = int(graph.poses.nbytes + adj.data.nbytes + adj.indices.nbytes + adj.indptr.nbytes
                 + (0 if graph.active is None else graph.active.nbytes))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {
        "lattice_graph_s": wall, "lattice_graph_cpu_s": cpu, "lattice_graph_nodes": graph.node_count,
        "lattice_graph_edges": graph.edge_count, "lattice_graph_motions_checked": checker.motions_checked,
        "lattice_graph_bytes": nbytes, "peak_rss_with_graph_mb": rss,
        "lattice_graph_cpu_over_map_cpu": cpu / result["map_cpu_s"],
        "planner_layers_cpu_over_map_cpu": (cpu + result["stand_layer_cpu_s"]) / result["map_cpu_s"],
        "planner_layers_peak_rss_over_map": rss / result["peak_rss_mb"],
    }


def _run(args: argparse.Namespace) -> int:
    # the site generator and map builder (open3d, trimesh): only for this command
    from server.sim.site_map import validate_site_args
    from server.sim.sites import generate_site

    validate_site_args(args.site, args.size, args.resolution)
    t0 = time.perf_counter()
    site = generate_site(args.site, seed=args.seed, size_m=args.size)
    site_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        mesh = Path(tmp) / "mesh.npz"
        np.savez(mesh, vertices=site.vertices, triangles=site.triangles)
        child_args = {k: getattr(args, k) for k in ("site", "seed", "size", "resolution", "queries")}
        result = run_in_child(_child, str(mesh), child_args, name="map bench worker",
                              timeout_s=CHILD_LIMIT_S, reraise=(EuropaNavError,))
    out = {
        "bench": "map",
        "site_id": args.site,
        "seed": args.seed,
        "size_m": args.size,
        "site_generation_s": site_s,
        **result,
        "provenance": provenance(getattr(args, "command_line", None)),
    }
    print(json.dumps(out, indent=2))
    return 0
