"""Cost of learned mode costs in the planner's hot path (issue 21): the per-map grid build and
the compiled motion checks with the learned grid against the fixed factor, in one run.

    PYTHONPATH=. python scripts/mode_cost_bench.py [--site 1] [--seed 0] [--motions 400]
        [--model server/autonomy/energy_model/learned_mode_costs.json]

Prints JSON: grid build seconds, motions/s fixed and learned (median of 3 alternating rounds)
and their ratio, and how many verdicts agree (validity must not change; costs differ).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from server.autonomy.energy_model import ModeCostModel
from server.autonomy.energy_model.terrain_features import learned_cost_grid
from server.autonomy.planner import MotionChecker
from server.autonomy.planner.motion_equivalence import random_motions
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.mission.mode_costs import DEFAULT_MODEL_PATH
from server.sim.site_map import load_or_build_site_map


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--motions", type=int, default=400)
    ap.add_argument("--model", default=str(DEFAULT_MODEL_PATH))
    args = ap.parse_args()
    tmap = load_or_build_site_map(args.site, args.seed, 40.0)
    model = ModeCostModel.load(args.model)
    t0 = time.perf_counter()
    grid = learned_cost_grid(model, tmap)
    build_s = time.perf_counter() - t0
    settler = Settler(tmap, DEFAULT_SPEC)
    fixed, learned = MotionChecker(settler, 2), MotionChecker(settler, 2, cost_grid=grid)
    starts, ends = random_motions(fixed, args.motions, seed=1)
    fixed.verdict(tuple(starts[0]), tuple(ends[0]))  # compile once
    learned.verdict(tuple(starts[0]), tuple(ends[0]))
    rates: dict[str, list[float]] = {"fixed": [], "learned": []}
    agree = 0
    for _ in range(3):
        for name, ck in (("fixed", fixed), ("learned", learned)):
            t0 = time.perf_counter()
            out = [ck.verdict(tuple(s), tuple(e))[0] for s, e in zip(starts, ends, strict=True)]
            rates[name].append(len(out) / (time.perf_counter() - t0))
            if name == "fixed":
                ref = out
            else:
                agree = sum(a == b for a, b in zip(ref, out, strict=True))
    med = {k: statistics.median(v) for k, v in rates.items()}
    print(json.dumps({"site": args.site, "seed": args.seed, "grid_build_s": round(build_s, 3),
                      "grid_cells": int(grid.weights[0].size), "motions": len(starts),
                      "motions_per_s_fixed": round(med["fixed"], 1),
                      "motions_per_s_learned": round(med["learned"], 1),
                      "learned_over_fixed": round(med["learned"] / med["fixed"], 3),
                      "verdicts_agree": agree}, indent=2))


if __name__ == "__main__":
    main()
