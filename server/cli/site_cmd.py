"""``rover site show|export``: generate a terrain site, print its statistics or write its mesh."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict

from server.sim.site import Site


def _add_site_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--site", type=int, required=True, help="site type: 1 benign, 2 rough, 3 ridges")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--size", type=float, default=40.0, help="site side in metres, 5-100 (default 40)")
    p.add_argument("--resolution", type=float, default=0.05, help="mesh node spacing in metres (default 0.05)")


def register(subparsers: argparse._SubParsersAction) -> None:
    site = subparsers.add_parser("site", help="procedural terrain sites (stats, mesh export)")
    sub = site.add_subparsers(dest="site_command", required=True)
    show = sub.add_parser("show", help="generate a site and print its feature statistics")
    _add_site_args(show)
    show.add_argument("--json", action="store_true", help="print the full JSON summary")
    show.set_defaults(func=_show)
    export = sub.add_parser("export", help="generate a site and write its mesh as PLY")
    _add_site_args(export)
    export.add_argument("--out", required=True, help="output .ply file")
    export.set_defaults(func=_export)


def site_summary(site: Site) -> dict[str, object]:
    """JSON-able summary of a Site: ids, mission, fragile patches and stats."""
    return {
        "site_id": site.site_id,
        "seed": site.seed,
        "size_m": site.size_m,
        "mission": asdict(site.mission) if site.mission else None,
        "fragile": [asdict(f) for f in site.fragile],
        "stats": site.stats,
    }


def _show(args: argparse.Namespace) -> int:
    # the site generator (open3d, trimesh): only when this runs
    from server.sim.sites import generate_site

    site = generate_site(args.site, seed=args.seed, size_m=args.size, resolution_m=args.resolution)
    summary = site_summary(site)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    st = site.stats
    keys = ("site_name", "size_m", "n_vertices", "n_triangles", "roughness_m", "n_plates",
            "n_nodules", "n_pinnacles", "nodule_density_per_m2", "nodule_height_m",
            "pinnacle_height_m", "n_ridges", "ridge_height_m", "n_slabs", "overhang_count",
            "overhang_area_m2", "overhang_clearance_m", "max_feature_height_m",
            "drivable_fraction", "n_fragile", "generation_s", "mesh_sha256")
    print(f"site {site.site_id} seed {site.seed}")
    for k in keys:
        print(f"  {k:24s} {st.get(k)}")
    hist = st["height_histogram"]
    assert isinstance(hist, dict)
    print("  height histogram (m):")
    edges, counts = hist["bin_edges_m"], hist["counts"]
    for lo, hi, c in zip(edges[:-1], edges[1:], counts, strict=True):
        print(f"    [{lo:+.3f}, {hi:+.3f}) {c}")
    print(f"  mission {summary['mission']}")
    print(f"  fragile {summary['fragile']}")
    return 0


def _export(args: argparse.Namespace) -> int:
    # the site generator (open3d, trimesh): only when this runs
    from server.sim.sites import generate_site, save_site_mesh

    site = generate_site(args.site, seed=args.seed, size_m=args.size, resolution_m=args.resolution)
    path = save_site_mesh(site, args.out)
    print(json.dumps({"out": str(path), "n_vertices": len(site.vertices),
                      "n_triangles": len(site.triangles), "mesh_sha256": site.stats["mesh_sha256"]}))
    return 0
