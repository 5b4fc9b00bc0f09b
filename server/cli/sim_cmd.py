"""``rover sim drive``: drive the simulated rover at a constant twist and report (JSON).

Example: ``rover sim drive --site 2 --seed 0 --seconds 30 --mode active --vx 0.1 --json``
reports distance_m, energy_kj_per_m, peak_roll_deg, peak_pitch_deg, failures and rtf.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from server.autonomy.errors import InvalidInput

SCENARIOS = ("flat", "step", "nodules")


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser("sim", help="the PyBullet rover on its own")
    group = sim.add_subparsers(dest="sim_command", required=True)
    p = group.add_parser("drive", help="drive at a constant twist and report (JSON)")
    p.add_argument("--site", type=int, default=1, choices=(1, 2, 3), help="generated site id")
    p.add_argument("--scenario", choices=SCENARIOS, default=None,
                   help="use a small synthetic site instead of --site")
    p.add_argument("--size", type=float, default=20.0, help="site side length (m)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, default=30.0, help="sim time to drive (s)")
    p.add_argument("--mode", choices=("passive", "active"), default="active")
    p.add_argument("--vx", type=float, default=0.1, help="forward speed (m/s)")
    p.add_argument("--wz", type=float, default=0.0, help="yaw rate (rad/s)")
    p.add_argument("--start", default=None, metavar="X,Y,YAW", help="start pose (default: the site's)")
    p.add_argument("--lidar", action="store_true", help="simulate the LiDAR at 10 Hz")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_drive)


def make_site(args: argparse.Namespace) -> Any:
    """The site named by --scenario or --site/--seed/--size."""
    # the site generator (open3d, trimesh): only when this runs
    from server.sim.sites import generate_site
    from server.sim.sites.scenarios import flat_site, nodule_field_site, step_site

    if args.scenario == "flat":
        return flat_site(args.size)
    if args.scenario == "step":
        return step_site(0.3, args.size)
    if args.scenario == "nodules":
        return nodule_field_site(args.size, seed=args.seed)
    return generate_site(args.site, args.seed, args.size)


def parse_start(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError as exc:
        raise InvalidInput(f"--start must be X,Y,YAW (m, m, rad), got {text!r}") from exc
    return x, y, yaw


def _drive(args: argparse.Namespace) -> int:
    from server.sim.drive import run_drive  # pybullet and open3d: only when this runs

    site = make_site(args)
    result = run_drive(site, args.mode, args.seconds, args.vx, args.wz, start=parse_start(args.start),
                       seed=args.seed, lidar=args.lidar)
    out = result.to_dict()
    out.update({"site": args.scenario or args.site, "seed": args.seed, "mode": args.mode, "vx_mps": args.vx})
    print(json.dumps(out, indent=2, default=float))
    return 0
