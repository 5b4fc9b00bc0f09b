"""The RSS of a site-1 SLAM mission's process as run_mission builds it, up to its first plan.

    PYTHONPATH=. python scripts/rss_mission_start.py [--site 1] [--size 40]

Builds the parts in the mission's own order in this one process (the world: site, survey
map, SimRover with its LiDAR; the SLAM localizer; the plan function's Planner and a first
plan) and prints the RSS and the peak (``ru_maxrss``) after each, and what glibc's
``malloc_trim`` gives back where the mission now calls it (server/mission/heap.py).
Unlike ``scripts/rss_makeup.py`` (which also builds the terrain meshes and the raycaster
apart, so their sizes can be read, and holds both copies) nothing is counted twice.
Backs docs/benchmarks.md, issue 20.
"""

from __future__ import annotations

import argparse
import os
import resource

import psutil

_PROC = psutil.Process()


def _rss(tag: str) -> None:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"{tag:40s} {_PROC.memory_info().rss / 2**20:8.1f} MB   peak {peak:8.1f} MB",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--size", type=float, default=40.0)
    args = ap.parse_args()
    _rss("start")
    from server.autonomy.localization.slam import SlamLocalizer
    from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
    from server.mission.config import MissionConfig
    from server.mission.heap import release_freed_memory
    from server.mission.plan_fn import make_plan_fn
    from server.mission.world import WorldRequest
    from server.sim.mission_world import open_sim_world

    _rss("imports")
    world = open_sim_world(WorldRequest(site_id=args.site, seed=0, size_m=args.size,
                                        lidar=True, global_map=True), SPEC)
    _rss("world (site, map, SimRover + LiDAR)")
    release_freed_memory()
    _rss("  after malloc_trim")
    SlamLocalizer(SPEC, world.global_map, world.truth().world_from_rover, seed=0)
    _rss("+ SlamLocalizer")
    if world.suggested_goals:
        plan = make_plan_fn(SPEC, MissionConfig(site_id=args.site, size_m=args.size))
        plan(world.global_map, world.start, world.suggested_goals[0], ())
        _rss("+ Planner and first plan")
        release_freed_memory()
        _rss("  after malloc_trim")


if __name__ == "__main__":
    main()
    os._exit(0)  # a process that planned (ompl) can crash at interpreter exit
