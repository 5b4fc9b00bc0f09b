"""Planning success and motion-check speed before and after the hub-clearance calibration.

Run from the repository root (issue 21's "planning success drops by at most 5 points"):

    python scripts/plan_success_hub.py --sites 1,2 --goals 8 --index 1 \
        --set hub_clearance_m=0.0 [--set face_slope_deg=25 --set step_climb_active_m=0.125]

Per site: the site of evaluation seed ``--index`` of the stream ``bench conservatism/site<S>``
(its survey map from the map cache), the site's suggested start, and ``--goals`` goals 8-15 m
away, goal k drawn like ``rover bench api-plan`` draws them (``pick_goals`` from its own
generator, seed ``protocol_seed("evaluation", "bench plan-success/site<S>", k)``). Each goal
is planned with the mission's own plan function (``make_plan_fn``, ``MissionConfig``
defaults, ``plan_budget="motions"``: the same seed plans the same path on any machine) twice:
with the rover before the calibration (each ``CALIBRATION_PROVENANCE`` field at its "before"
value: no hub test, the old face and step numbers) and after it (``RoverSpec``'s defaults,
with ``--set field=value`` written over them to try a backed-off value). A plan succeeds
when its path is "exact"; a failed plan (an error or a partial path) counts, never dropped.

Then the motion checker's speed: ``--motions`` random motions on the site's map
(``motion_equivalence.random_motions``), ``check_batch`` with each spec in turn, ``--repeat``
times, interleaved in this one process; the ratio of the medians (after / before) is the
slowdown of the hub test, comparable on a loaded machine. Prints one JSON object and ends
with ``os._exit`` (ompl's crash at exit).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

STREAM = "bench plan-success/site{site}"


def main() -> None:
    from server.autonomy.planner.motion import MotionChecker
    from server.autonomy.planner.motion_equivalence import random_motions
    from server.autonomy.rover_spec import CALIBRATION_PROVENANCE, DEFAULT_SPEC
    from server.autonomy.seeds import protocol_seed
    from server.autonomy.settle import Settler
    from server.campaign.provenance import provenance
    from server.mission.config import MissionConfig
    from server.mission.plan_fn import make_plan_fn
    from server.sim.site_map import load_or_build_site_map
    from server.sim.sites import generate_site
    from server.sim.sites.goals import pick_goals

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sites", default="1,2,3")
    ap.add_argument("--goals", type=int, default=10)
    ap.add_argument("--index", type=int, default=1, help="evaluation seed index of the sites")
    ap.add_argument("--size", type=float, default=40.0)
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="a RoverSpec float written over the calibrated defaults (repeatable)")
    ap.add_argument("--motions", type=int, default=2000, help="motions per speed measurement")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=None, help="also write the JSON here")
    args = ap.parse_args()

    before = {k: float(v["before"]) for k, v in CALIBRATION_PROVENANCE.items()}  # type: ignore[arg-type]
    after = {k: getattr(DEFAULT_SPEC, k) for k in CALIBRATION_PROVENANCE}
    after.update({k: float(v) for k, v in (item.split("=", 1) for item in args.set)})
    specs = {"before": dataclasses.replace(DEFAULT_SPEC, **before), "after": dataclasses.replace(DEFAULT_SPEC, **after)}
    doc: dict = {"script": "scripts/plan_success_hub.py",
                 "before": {k: v if math.isfinite(v) else "off" for k, v in before.items()},
                 "after": {k: v if math.isfinite(v) else "off" for k, v in after.items()},
                 "provenance": provenance(" ".join(["python", *sys.argv])), "sites": {}}
    totals = {k: [0, 0] for k in specs}
    for site_id in [int(s) for s in args.sites.split(",")]:
        seed = protocol_seed("evaluation", f"bench conservatism/site{site_id}", args.index)
        site = generate_site(site_id, seed, args.size)
        tmap = load_or_build_site_map(site_id, seed, args.size)
        start = tuple(float(v) for v in site.mission.start)
        goals = [pick_goals(site, np.random.default_rng(protocol_seed("evaluation", STREAM.format(site=site_id), k)),
                            1, 8.0, 15.0)[0] for k in range(args.goals)]
        cfg = MissionConfig(site_id=site_id, seed=seed, plan_budget="motions")
        out: dict = {"site_seed": seed, "start": start, "plans": {}}
        for name, spec in specs.items():
            plan = make_plan_fn(spec, cfg)
            rows = []
            for goal in goals:
                t0 = time.perf_counter()
                try:
                    path = plan(tmap, start, goal, ())
                    status, err = path.status, ""
                except Exception as exc:  # a failed plan counts; its reason is kept
                    status, err = "error", f"{type(exc).__name__}: {str(exc)[:160]}"
                rows.append({"goal": list(goal), "status": status, "error": err,
                             "wall_s": round(time.perf_counter() - t0, 2)})
            ok = sum(r["status"] == "exact" for r in rows)
            totals[name][0] += ok
            totals[name][1] += len(rows)
            out["plans"][name] = {"exact": ok, "n": len(rows), "success": round(ok / len(rows), 4), "rows": rows}
        checkers = {k: MotionChecker(Settler(tmap, s), 2) for k, s in specs.items()}
        starts, ends = random_motions(checkers["before"], args.motions, seed=site_id)
        times: dict[str, list[float]] = {k: [] for k in specs}
        valid: dict[str, int] = {}
        for _ in range(args.repeat):
            for k, ch in checkers.items():
                t0 = time.perf_counter()
                v = ch.check_batch(starts, ends)
                times[k].append(time.perf_counter() - t0)
                valid[k] = int(v.sum())
        med = {k: statistics.median(t) for k, t in times.items()}
        out["motion_check"] = {"motions": args.motions, "repeat": args.repeat, "valid": valid,
                               "median_s": {k: round(v, 4) for k, v in med.items()},
                               "ratio_after_before": round(med["after"] / med["before"], 3)}
        doc["sites"][str(site_id)] = out
        print(json.dumps({"site": site_id, **{k: out["plans"][k]["exact"] for k in specs},
                          "ratio": out["motion_check"]["ratio_after_before"]}), file=sys.stderr, flush=True)
    doc["success"] = {k: {"exact": v[0], "n": v[1], "rate": round(v[0] / v[1], 4) if v[1] else None}
                      for k, v in totals.items()}
    doc["load_end"] = [round(x, 2) for x in os.getloadavg()]
    text = json.dumps(doc, indent=1)
    if args.out:
        Path(args.out).write_text(text + "\n")
    print(text, flush=True)
    sys.stderr.flush()
    os._exit(0)  # ompl crashes at interpreter exit


if __name__ == "__main__":
    main()
