"""Is what a plan needed freed when the next plan has other keep-outs?

    PYTHONPATH=. python scripts/check_planner_release.py [--size 12] [--plans 3]

Plans ``--plans`` times on site 1's map (``--size`` m) through the mission's plan function
with a keep-out that moves each time (as after a recovery, when the navigator re-shrinks
the keep-outs before every plan) and prints, after ``gc.collect()``, the RSS and how many
Planner and Settler objects are alive. Expected: one Planner, two Settlers (the map's and
the current keep-outs') and a flat RSS. Before 5ed33a9 each leg's OMPL problem stayed alive
(a reference cycle through OMPL's C++-held sampler allocator), with its settler: on the
40 m map +170 MB a plan while keep-outs were a map copy (main at 7d44dd9), +16 MB a plan
after they became a local patch (1b205f0). Backs docs/benchmarks.md (issue 20).
"""

from __future__ import annotations

import argparse
import gc
import os

import psutil

from server.autonomy.planner import Planner
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.mission.config import MissionConfig
from server.mission.plan_fn import make_plan_fn
from server.sim.site_map import load_or_build_site_map
from server.sim.sites import generate_site


def _alive(cls: type) -> int:
    return sum(1 for o in gc.get_objects() if isinstance(o, cls))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=float, default=12.0)
    ap.add_argument("--plans", type=int, default=3)
    args = ap.parse_args()
    site = generate_site(1, 0, args.size)
    if site.mission is not None:
        start = tuple(float(v) for v in site.mission.start)
        goal = tuple(float(v) for v in site.mission.goals[0])
    else:
        c = args.size / 2
        start, goal = (c, c, 0.0), (c + 3.0, c + 3.0)
    tmap = load_or_build_site_map(1, 0, args.size)
    fn = make_plan_fn(DEFAULT_SPEC, MissionConfig(site_id=1, size_m=args.size))
    proc = psutil.Process()
    for k in range(args.plans):
        keep_out = KeepOut(start[0] + 3.0 + 0.1 * k, start[1] + 3.0, 0.3, 5.0)
        try:
            fn(tmap, start, goal, (keep_out,))
        except Exception as exc:  # noqa: BLE001 (a diagnosis: report and go on)
            print("plan failed:", type(exc).__name__, str(exc)[:80])
        gc.collect()
        print(f"after plan {k}: RSS {proc.memory_info().rss / 2**20:7.1f} MB, Planners "
              f"alive {_alive(Planner)}, Settlers alive {_alive(Settler)}", flush=True)


if __name__ == "__main__":
    main()
    os._exit(0)  # a process that planned (ompl) can crash at interpreter exit
