"""``rover bench slam``: LiDAR localization accuracy and speed on a generated site (JSON).

Prints ate_rmse_m (SLAM with the global map), odometry_drift_pct (odometry alone, % of the
distance), mean/median/p95_scan_ms (on the PyBullet drive by default, ``--drive kinematic``
for the kinematic one), start-up relocalization checks and more; see server/sim/slam_bench.py.
``rover bench slam-libs``: the odometry libraries compared on one drive
(server/sim/slam_lib_compare.py).
"""

from __future__ import annotations

import argparse
import json
import time

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers


def register(subparsers: argparse._SubParsersAction) -> None:
    group = bench_subparsers(subparsers)
    p = group.add_parser("slam", help="LiDAR localization: ATE, odometry drift, ms per scan")
    p.add_argument("--site", type=int, default=1, choices=(1, 2, 3))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=float, default=40.0, help="site side (m)")
    p.add_argument("--seconds", type=float, default=200.0, help="drive time (s, sim)")
    p.add_argument("--length", type=float, default=20.0, help="path length (m)")
    p.add_argument("--speed", type=float, default=None, help="m/s (default: nominal)")
    p.add_argument("--guess-m", type=float, default=1.0, help="start-up guess error (m)")
    p.add_argument("--guess-deg", type=float, default=10.0, help="start-up guess error (deg)")
    p.add_argument("--map-resolution", type=float, default=0.05,
                   help="voxel size of the global survey map (m)")
    p.add_argument("--drive", default="pybullet",
                   help="pybullet: the rover as missions run it (slip, active suspension); "
                        "kinematic: poses on the terrain, no slip (server/sim/slam_bench.DRIVES)")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_run)
    q = group.add_parser("slam-libs", help="odometry libraries on the same drive (JSON)")
    q.add_argument("--site", type=int, default=2, choices=(1, 2, 3))
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--size", type=float, default=40.0, help="site side (m)")
    q.add_argument("--seconds", type=float, default=50.0, help="drive time (s, sim)")
    q.add_argument("--backend", action="append", default=None,
                   help="small_gicp_vgicp, open3d_icp, kiss_icp, ours (default: all)")
    q.add_argument("--json", action="store_true", help="(output is always JSON)")
    q.set_defaults(func=_libs)


def _run(args: argparse.Namespace) -> int:
    # the simulator (open3d, trimesh) and the SLAM libraries (small_gicp): only for this
    from server.sim.site_map import load_or_build_site_map
    from server.sim.sites import generate_site
    from server.sim.slam_bench import DRIVES, SlamBenchConfig, run_slam_bench

    if args.drive not in DRIVES:
        raise InvalidInput(f"drive must be one of {DRIVES}, got {args.drive!r}")
    cfg = SlamBenchConfig(site_id=args.site, seed=args.seed, size_m=args.size,
                          seconds=args.seconds, length_m=args.length, speed_mps=args.speed,
                          guess_m=args.guess_m, guess_deg=args.guess_deg, drive=args.drive)
    t0 = time.perf_counter()
    site = generate_site(args.site, args.seed, args.size)
    gmap = load_or_build_site_map(args.site, args.seed, args.size, args.map_resolution)
    prep_s = time.perf_counter() - t0
    out = run_slam_bench(cfg, site, gmap)
    out["site_and_map_s"] = prep_s
    out["provenance"] = provenance(getattr(args, "command_line", None))
    print(json.dumps(out, indent=2))
    return 0


def _libs(args: argparse.Namespace) -> int:
    # the simulator (open3d, trimesh) and the SLAM libraries (small_gicp): only for this
    from server.sim.sites import generate_site
    from server.sim.slam_lib_compare import BACKENDS, compare_odometry

    site = generate_site(args.site, args.seed, args.size)
    backends = tuple(args.backend) if args.backend else BACKENDS
    out = compare_odometry(site, DEFAULT_SPEC, args.seconds, args.seed, backends)
    print(json.dumps({**out, "provenance": provenance(getattr(args, "command_line", None))},
                     indent=2))
    return 0
