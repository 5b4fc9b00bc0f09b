"""What a site-1 SLAM mission's resident memory is made of before it drives a metre.

    PYTHONPATH=. python scripts/rss_makeup.py [--site 1] [--size 40]

Builds the parts one at a time in this process and prints the RSS after each: imports,
the generated site, the global map (with its array sizes), the LiDAR raycaster and the
PyBullet terrain meshes apart, the whole SimRover, the SLAM localizer, the Planner and a
first plan. Backs "What the RSS is made of" in docs/benchmarks.md (issue 20).
"""

from __future__ import annotations

import argparse
import ctypes
import os

import psutil

_PROC = psutil.Process()


def _rss(tag: str) -> None:
    print(f"{tag:44s} {_PROC.memory_info().rss / 2**20:8.1f} MB", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--size", type=float, default=40.0)
    args = ap.parse_args()
    _rss("start")
    import numpy as np
    import open3d  # noqa: F401
    import pybullet as p
    import small_gicp  # noqa: F401

    _rss("imports numpy/open3d/pybullet/small_gicp")
    from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
    from server.sim.raycast import MeshRaycaster
    from server.sim.site_map import load_or_build_site_map
    from server.sim.sites import generate_site
    from server.sim.terrain_body import TerrainBody

    site = generate_site(args.site, 0, args.size)
    _rss("site generated")
    gm = load_or_build_site_map(args.site, 0, args.size)
    _rss("global map loaded")
    print("  map arrays (MB):", {k: round(v.nbytes / 2**20, 1) for k, v in vars(gm).items()
                                 if isinstance(v, np.ndarray)})
    MeshRaycaster(site.vertices, site.triangles)
    _rss("+ LiDAR raycaster alone (open3d scene)")
    client = p.connect(p.DIRECT)
    TerrainBody(client, site, SPEC.wheel_friction)
    _rss("+ PyBullet terrain meshes alone")
    ctypes.CDLL("libc.so.6").malloc_trim(0)
    _rss("  after malloc_trim")
    p.disconnect(client)
    from server.sim.sim_rover import SimRover

    rover = SimRover(site, SPEC, seed=0, lidar=True)
    _rss("+ SimRover with LiDAR, settled")
    from server.autonomy.localization.slam import SlamLocalizer

    SlamLocalizer(SPEC, gm, rover.truth().world_from_rover)
    _rss("+ SlamLocalizer (global registrar)")
    from server.autonomy.planner import Planner

    planner = Planner(gm, SPEC)
    _rss("+ Planner")
    if site.mission is not None:
        s, g = site.mission.start, site.mission.goals[0]
        planner.plan((s[0], s[1], s[2]), [tuple(g)], time_s=5.0, stop_at_first=True, seed=0,
                     max_motions=1000)
        _rss("+ first plan")


if __name__ == "__main__":
    main()
    os._exit(0)  # a process that planned (ompl) can crash at interpreter exit
