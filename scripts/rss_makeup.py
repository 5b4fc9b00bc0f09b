"""What a site-1 SLAM mission's resident memory is made of before it drives a metre.

    PYTHONPATH=. python scripts/rss_makeup.py [--site 1] [--size 40] [--mission-order]

Builds the parts one at a time in this process and prints the RSS after each: imports,
the generated site, the global map (with its array sizes), the LiDAR raycaster and the
PyBullet terrain meshes apart, the whole SimRover, the SLAM localizer, the Planner and a
first plan. PyBullet does not give the first terrain back at disconnect, so this total
counts the terrain twice; ``--mission-order`` builds the parts as ``run_mission`` does
(world, SLAM, plan function and first plan), each once. Backs "What the RSS is made of"
in docs/benchmarks.md (issue 20).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import resource

import psutil

_PROC = psutil.Process()


def _rss(tag: str) -> None:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"{tag:44s} {_PROC.memory_info().rss / 2**20:8.1f} MB   peak {peak:8.1f} MB",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--size", type=float, default=40.0)
    ap.add_argument("--mission-order", action="store_true",
                    help="build the parts as run_mission does, each once, up to its first plan")
    args = ap.parse_args()
    if args.mission_order:
        mission_order(args.site, args.size)
        return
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


def mission_order(site: int, size: float) -> None:
    """The mission's own order in this one process (nothing counted twice), with the peak
    (``ru_maxrss``) and what ``malloc_trim`` gives back where the mission calls it
    (server/mission/heap.py)."""
    _rss("start")
    from server.autonomy.localization.slam import SlamLocalizer
    from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
    from server.mission.config import MissionConfig
    from server.mission.heap import release_freed_memory
    from server.mission.plan_fn import make_plan_fn
    from server.mission.world import WorldRequest
    from server.sim.mission_world import open_sim_world

    _rss("imports")
    world = open_sim_world(WorldRequest(site_id=site, seed=0, size_m=size,
                                        lidar=True, global_map=True), SPEC)
    _rss("world (site, map, SimRover + LiDAR)")
    release_freed_memory()
    _rss("  after malloc_trim")
    SlamLocalizer(SPEC, world.global_map, world.truth().world_from_rover, seed=0)
    _rss("+ SlamLocalizer")
    if world.suggested_goals:
        plan = make_plan_fn(SPEC, MissionConfig(site_id=site, size_m=size))
        plan(world.global_map, world.start, world.suggested_goals[0], ())
        _rss("+ Planner and first plan")
        release_freed_memory()
        _rss("  after malloc_trim")


if __name__ == "__main__":
    main()
    os._exit(0)  # a process that planned (ompl) can crash at interpreter exit
