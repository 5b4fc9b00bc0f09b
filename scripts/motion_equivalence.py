"""Compare the compiled motion verdicts with today's (reference) checker on random motions.

Run from the repository root:

    python scripts/motion_equivalence.py --sites 2,3 --seed 0 --motions 10000 --motion-seed 1

For each site map (built or loaded like ``rover bench planner`` does) it draws ``--motions``
random motions (``motion_equivalence.random_motions``: settled starts, ends up to
``--max-length`` m away, half of them settled), judges each with ``MotionChecker.verdict``
and ``MotionChecker.check_reference`` under the two-mode policy, and prints one JSON object
per site: counts, false accepts and false rejects (each listed with both checkers' reasons),
the largest cost difference and both checkers' motions per second.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sites", default="2,3")
    ap.add_argument("--seed", type=int, default=0, help="site seed")
    ap.add_argument("--size", type=float, default=40.0)
    ap.add_argument("--motions", type=int, default=10000)
    ap.add_argument("--motion-seed", type=int, default=1)
    ap.add_argument("--max-length", type=float, default=5.0)
    ap.add_argument("--modes", type=int, default=2, choices=(1, 2))
    args = ap.parse_args()

    from server.autonomy.planner.motion import MotionChecker
    from server.autonomy.planner.motion_equivalence import compare, random_motions
    from server.autonomy.rover_spec import DEFAULT_SPEC
    from server.autonomy.settle import Settler
    from server.sim.site_map import load_or_build_site_map

    for site in (int(s) for s in args.sites.split(",") if s):
        tmap = load_or_build_site_map(site, seed=args.seed, size_m=args.size)
        checker = MotionChecker(Settler(tmap, DEFAULT_SPEC), args.modes)
        checker.verdict((0.0, 0.0, 0.0), (0.1, 0.0, 0.0))  # compile or load the kernel
        starts, ends = random_motions(checker, args.motions, seed=args.motion_seed, max_length_m=args.max_length)
        out = compare(checker, starts, ends)
        row = {"site": site, "seed": args.seed, "motion_seed": args.motion_seed, "modes": args.modes,
               "max_length_m": args.max_length, **out.summary(),
               "false_accept_motions": [asdict(d) for d in out.false_accepts],
               "false_reject_motions": [asdict(d) for d in out.false_rejects]}
        print(json.dumps(row), flush=True)
    os._exit(0)


if __name__ == "__main__":
    main()
