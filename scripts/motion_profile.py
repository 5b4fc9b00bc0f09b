"""Diagnose motion validation: what ABIT* asks the checker and where one check spends time.

Run from the repository root:

    python scripts/motion_profile.py --site 2 --seed 0 --time 10 [--profile] [--reference]

1. Plans one ABIT* query (a settleable start and goal ``--dist`` m apart, drawn from
   ``--seed``) for ``--time`` s and records every motion the planner asks the checker.
2. Prints the motions' length distribution, the valid fraction, the reasons of the
   rejections and the checker's rate (motions/s) while planning.
3. Replays the recorded motions through a fresh checker (``--reference``: the reference
   checker kept from before the fast path) and reports motions/s; with ``--profile`` the
   replay runs under cProfile and the top functions by cumulative time are printed.
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import json
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--site", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--size", type=float, default=40.0)
    ap.add_argument("--time", type=float, default=10.0)
    ap.add_argument("--dist", type=float, default=15.0, help="start-goal distance (m)")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--reference", action="store_true", help="replay with the reference checker")
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args()

    from server.autonomy.planner import Planner
    from server.autonomy.planner.motion import MotionChecker
    from server.sim.site_map import load_or_build_site_map

    tmap = load_or_build_site_map(args.site, seed=args.seed, size_m=args.size)
    planner = Planner(tmap)
    rng = np.random.default_rng(args.seed)
    (x0, y0), (x1, y1) = planner.bounds_xy
    from server.autonomy.planner.sampler import StateValidity

    validity = StateValidity(planner.settler, 2)
    start = goal = None
    for _ in range(200):
        s = (rng.uniform(x0 + 2, x1 - 2), rng.uniform(y0 + 2, y1 - 2), rng.uniform(-np.pi, np.pi))
        a = rng.uniform(-np.pi, np.pi)
        g = (s[0] + args.dist * np.cos(a), s[1] + args.dist * np.sin(a), a)
        if not (x0 + 2 < g[0] < x1 - 2 and y0 + 2 < g[1] < y1 - 2):
            continue
        if validity(*s) and validity(*g):
            start, goal = s, g
            break
    if start is None or goal is None:
        print("no settleable start/goal pair found", file=sys.stderr)
        os._exit(1)

    asked: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    orig = MotionChecker.verdict

    def recording(self: MotionChecker, s0: tuple[float, float, float], s1: tuple[float, float, float]) -> object:
        asked.append((tuple(s0), tuple(s1)))
        return orig(self, s0, s1)

    MotionChecker.verdict = recording  # type: ignore[method-assign]
    t0 = time.perf_counter()
    path = planner.plan(start, [goal], time_s=args.time, seed=args.seed)
    wall = time.perf_counter() - t0
    MotionChecker.verdict = orig  # type: ignore[method-assign]

    lengths = np.array([np.hypot(b[0] - a[0], b[1] - a[1]) for a, b in asked])
    checker = MotionChecker(planner.settler, 2, planner.motion_config)
    reasons: collections.Counter[str] = collections.Counter()
    t0 = time.perf_counter()
    prof = cProfile.Profile() if args.profile else None
    if prof is not None:
        prof.enable()
    for a, b in asked:
        if args.reference:
            chk = checker.check_reference(a, b)
            valid, failure = chk.valid, chk.failure
        else:
            valid, _, failure = checker.verdict(a, b)
        reasons["valid" if valid else failure.split(":")[-1].strip()] += 1
    if prof is not None:
        prof.disable()
    replay = time.perf_counter() - t0
    out = {
        "site": args.site, "seed": args.seed, "start": start, "goal": goal,
        "status": path.status, "first_solution_s": path.first_solution_s, "plan_wall_s": wall,
        "motions_asked": len(asked), "motions_per_s_planning": len(asked) / wall,
        "length_m_quantiles": {q: float(np.quantile(lengths, q)) for q in (0.1, 0.5, 0.9, 0.99)} if len(asked) else {},
        "replay_checker": "reference" if args.reference else "fast",
        "replay_motions_per_s": len(asked) / replay if replay > 0 else None,
        "replay_outcomes": dict(reasons.most_common()),
    }
    print(json.dumps(out, indent=2), flush=True)
    if prof is not None:
        pstats.Stats(prof, stream=sys.stderr).sort_stats("cumulative").print_stats(args.top)
    sys.stderr.flush()
    os._exit(0)  # OMPL can crash at interpreter exit


if __name__ == "__main__":
    main()
