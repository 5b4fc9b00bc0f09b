"""``rover map build``: build a site's global map (survey + ESDF) or a map of a user's cloud.

Prints a JSON summary (``--json``) with survey_s, integrate_s, esdf_s, total_s, voxel counts,
observed_fraction and peak_rss_mb. Simulated site maps go to the shared cache
(``maps/cache/site{N}_seed{S}_{size}m_{res}cm/``) unless ``--out`` is given, together with the
ground-truth mesh ``terrain_mesh.ply``.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.mapping.map_files import check_writable


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("map", help="build terrain maps (survey + signed distance field)")
    sub = p.add_subparsers(dest="map_command", required=True)
    b = sub.add_parser("build", help="build a site's map (or a user cloud's) and save it")
    b.add_argument("--site", type=int, help="site id: 1 benign, 2 rough, 3 ridges")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--size", type=float, default=40.0, help="site side (m), 5-100")
    b.add_argument("--resolution", type=float, default=0.05, help="voxel edge (m)")
    b.add_argument("--out", type=Path, help="output folder (default: the map cache)")
    b.add_argument("--cloud", type=Path, help="a PLY / PCD / XYZ point cloud instead of a site")
    b.add_argument(
        "--origins",
        help="scanner origin(s) of --cloud: 'x,y,z' or a cloud file with one origin per point",
    )
    b.add_argument("--rebuild", action="store_true", help="ignore a cached site map")
    b.add_argument("--json", action="store_true", help="print the summary as JSON")
    b.set_defaults(func=_run_build)


def peak_rss_mb() -> float:
    """Peak resident set size of this process (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _emit(summary: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    for k, v in summary.items():
        print(f"{k}: {v}")


def _run_build(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    if args.cloud is not None:
        summary = _build_cloud(args)
    else:
        if args.site is None:
            raise InvalidInput("give --site {1,2,3} (or --cloud FILE)")
        summary = _build_site(args)
    summary["total_s"] = time.perf_counter() - t0
    summary["peak_rss_mb"] = peak_rss_mb()
    _emit(summary, args.json)
    sys.stdout.flush()
    return 0


def _build_site(args: argparse.Namespace) -> dict[str, Any]:
    # the simulator's survey and site generator (open3d, trimesh): only when this runs
    from server.sim.site_map import (
        build_site_map,
        load_or_build_site_map,
        save_site_map,
        site_map_summary,
        validate_site_args,
    )
    from server.sim.sites import generate_site

    validate_site_args(args.site, args.size, args.resolution)
    if args.out is not None:
        check_writable(args.out)
        t0 = time.perf_counter()
        site = generate_site(args.site, seed=args.seed, size_m=args.size)
        site_s = time.perf_counter() - t0
        build = build_site_map(site, resolution_m=args.resolution)
        save_site_map(build, site, args.out)
        tmap, cached, out = build.tmap, False, args.out
        tmap.metadata["timings_s"]["site_s"] = site_s
    else:
        tmap = load_or_build_site_map(
            args.site, args.seed, args.size, args.resolution, rebuild=args.rebuild
        )
        out = Path(tmap.metadata["cache_dir"])
        cached = tmap.metadata.get("from_cache", False)
    timings = dict(tmap.metadata.get("timings_s", {}))
    return {
        "site_id": args.site,
        "seed": args.seed,
        "size_m": args.size,
        "out_dir": str(out),
        "from_cache": bool(cached),
        "stations": len(tmap.metadata.get("stations", [])),
        "rays_cast": tmap.metadata.get("rays_cast"),
        **{k: timings[k] for k in ("site_s", "survey_s", "integrate_s", "esdf_s", "map_s") if k in timings},
        **site_map_summary(tmap),
    }


def _build_cloud(args: argparse.Namespace) -> dict[str, Any]:
    # open3d (cloud reading) and the simulator's map summary: only when this runs
    from server.autonomy.mapping.cloud import (
        build_map_from_cloud,
        load_cloud_origins,
        load_point_cloud,
    )
    from server.sim.site_map import site_map_summary

    out = args.out if args.out is not None else Path("maps") / "user" / args.cloud.stem
    check_writable(out)
    t0 = time.perf_counter()
    pts, origins = load_point_cloud(args.cloud)
    if args.origins is not None:
        origins = load_cloud_origins(args.origins)
    load_s = time.perf_counter() - t0
    tmap = build_map_from_cloud(
        pts, origins, resolution_m=args.resolution, metadata={"cloud": str(args.cloud)}
    )
    map_s = time.perf_counter() - t0 - load_s
    tmap.save(out)
    return {
        "cloud": str(args.cloud),
        "points": int(len(pts)),
        "with_origins": origins is not None,
        "out_dir": str(out),
        "load_s": load_s,
        "esdf_s": tmap.metadata.get("esdf_s"),
        "map_s": map_s,
        **site_map_summary(tmap),
    }
