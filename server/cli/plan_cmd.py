"""``rover plan``: plan a path on a saved map (or a generated site's cached map).

Examples:
    rover plan --map maps/cache/site1_seed0_40m_5cm --start 5,5,0 --goal 25,20 --json
    rover plan --site 2 --seed 0 --start 8,8,0 --goal 24,22 --goal 30,10,1.57 --figure plan.png

Planning runs in this process (the CLI leaves through ``os._exit``, so an OMPL crash in a
destructor cannot change the exit code); ``--subprocess`` runs it in a worker process.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.recovery import KeepOut
from server.autonomy.terrain_map import TerrainMap
from server.campaign.plan_figure import save_plan_figure
from server.cli.mission_cmd import add_plan_options
from server.mission.mode_costs import mode_costs_for
from server.mission.plan_options import planner_budget


def parse_pose(text: str, what: str, need_yaw: bool) -> tuple[float, ...]:
    """Parse "x,y" or "x,y,yaw" (m, m, rad)."""
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) not in ((3,) if need_yaw else (2, 3)) or not all(math.isfinite(v) for v in vals):
        form = "x,y,yaw" if need_yaw else "x,y or x,y,yaw"
        raise InvalidInput(f"{what} {text!r} is not {form} (metres, radians), e.g. 5,5,0")
    return vals


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("plan", help="plan a rover path (settled SE(3) poses, modes)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--map", help="TerrainMap folder (from `rover map build` or the site cache)")
    src.add_argument("--site", type=int, choices=(1, 2, 3), help="use the cached map of this site")
    p.add_argument("--seed", type=int, default=0, help="site seed and planner seed (default 0)")
    p.add_argument("--size", type=float, default=40.0, help="site size for --site (m, default 40)")
    p.add_argument("--start", required=True, help="x,y,yaw (m, m, rad)")
    p.add_argument("--goal", action="append", required=True, help="x,y[,yaw]; repeat for more goals")
    add_plan_options(p, time_flag="--time")
    p.add_argument("--keep-out", action="append", default=[], metavar="X,Y,R[,ZTOP]",
                   help="a keep-out pillar to avoid: centre (m), radius (m), top in G (m; default "
                        "above the map); repeatable. A goal inside one exits 2 with the nearest "
                        "reachable point")
    p.add_argument("--partial", action="store_true", help="on failure return the best partial path")
    p.add_argument("--lattice-fallback", action="store_true",
                   help="when a leg finds no solution in --time, seed it from a 0.5 m grid search and retry")
    p.add_argument("--subprocess", action="store_true", help="plan in a worker process")
    p.add_argument("--figure", help="write a PNG of the path over the elevation map")
    p.add_argument("--json", action="store_true", help="print the PlannedPath as JSON")
    p.set_defaults(func=_run)


def load_map(args: argparse.Namespace) -> Any:
    """The TerrainMap named by --map or --site/--seed/--size."""
    if args.map:
        tmap = TerrainMap.load(args.map)
        # The planner's per-map layers (stand layer, lattice graph) are stored with the map's
        # files, under its fingerprint (a rebuilt map gets new ones); nothing is written to a
        # folder this process cannot write.
        tmap.metadata["cache_dir"] = str(args.map)
        return tmap
    from server.sim.site_map import load_or_build_site_map  # open3d, trimesh: --site only

    return load_or_build_site_map(args.site, seed=args.seed, size_m=args.size)


def parse_keep_out(text: str, z_default: float) -> KeepOut:
    """Parse "x,y,radius[,z_top]" (m); the top defaults to ``z_default``."""
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) == 3:
        vals.append(z_default)
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals) or vals[2] <= 0:
        raise InvalidInput(f"--keep-out {text!r} is not x,y,radius[,z_top] (metres, radius > 0), "
                           "e.g. 12.5,30,0.5")
    return KeepOut(vals[0], vals[1], vals[2], vals[3])


def _run(args: argparse.Namespace) -> int:
    start = parse_pose(args.start, "--start", need_yaw=True)
    goals = [parse_pose(g, "--goal", need_yaw=False) for g in args.goal]
    tmap = load_map(args)
    z_top = float(tmap.bounds_max[2]) + 1.0  # a pillar through the whole map
    keep_outs = tuple(parse_keep_out(k, z_top) for k in args.keep_out)
    time_s, max_motions = planner_budget(args.plan_time, args.plan_budget)
    mode_costs = mode_costs_for(args.mode_cost)
    kwargs = dict(planner=args.planner, time_s=time_s, max_motions=max_motions,
                  modes=args.modes, single_mode=args.single_mode,
                  stop_at_first=args.stop_at_first, seed=args.seed, allow_partial=args.partial,
                  lattice_fallback=args.lattice_fallback, mode_costs=mode_costs, keep_outs=keep_outs)
    if args.subprocess:
        from server.autonomy.planner import plan_in_subprocess  # ompl: only when planning

        src = args.map if args.map else tmap.metadata.get("cache_dir", tmap)
        path = plan_in_subprocess(src, start, goals, **kwargs)
    else:
        from server.autonomy.planner import Planner  # ompl: only when planning
        from server.autonomy.planner.map_layers import hold_map_graph  # ompl, numba: as above

        planner = Planner(tmap)
        # The map's stored lattice graph (built once with --lattice-fallback): a refused
        # goal's message then names the nearest point reachable from the start.
        hold_map_graph(planner, args.modes, args.single_mode, mode_costs, build=args.lattice_fallback)
        path = planner.plan(start, goals, **kwargs)
    if args.figure:
        save_plan_figure(tmap, path, args.figure, start=start, goals=goals)
    if args.json:
        print(json.dumps(path.to_dict()))
    else:
        active = sum(p.mode.value == "active" for p in path.poses)
        first = "-" if path.first_solution_s is None else f"{path.first_solution_s:.2f} s"
        print(f"{path.planner}: {path.status}, cost {path.cost:.2f}, length {path.length_m:.2f} m, "
              f"{len(path.poses)} poses ({active} active), first solution {first}, "
              f"planned {path.plan_time_s:.2f} s, counters {path.counters}")
        if args.figure:
            print(f"figure: {args.figure}")
    return 0 if path.status != "failed" else 1
