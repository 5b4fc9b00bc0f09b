"""Mission benchmarks under ``rover bench`` (JSON on stdout).

- ``rover bench mission``: speed of the whole loop (sim, SLAM, tracker, planning) as the
  real-time factor = simulated loop time / wall loop time, median of --repeat runs, with
  the wall-time breakdown per part.
- ``rover bench mission-recovery``: the same seeds with and without recovery; how many of
  the snag events that end a no-recovery run become completed traverses with recovery.
- ``rover bench mission-local``: global-map vs local-only mission on the same goals
  (translational and rotational distance side by side).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.navigator import SNAG_KINDS
from server.autonomy.seeds import protocol_seeds, seeds_kind
from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers
from server.cli.mission_cmd import parse_goal
from server.mission import run_mission
from server.mission.config import LOCALIZERS, MAP_KINDS, PLAN_BUDGETS, MissionConfig

SUMMARY_KEYS = ("status", "failure_class", "distance_m", "rot_distance_m",
                "rmse_wheel_contact_m", "failures", "recoveries", "raw_events",
                "energy_kj_per_m", "plan_time_s", "time_to_goal_s", "sim_s", "wall_s",
                "loop_wall_s", "loop_sim_s", "realtime_factor", "loop_cpu_s",
                "realtime_factor_cpu", "loop_main_cpu_s", "realtime_factor_main_cpu",
                "timings_s", "goals_reached")


def _common(p: argparse.ArgumentParser, site: int) -> None:
    p.add_argument("--site", type=int, default=site, choices=(1, 2, 3))
    p.add_argument("--size", type=float, default=40.0)
    p.add_argument("--goal", action="append", default=None, metavar="X,Y")
    p.add_argument("--goals", dest="goal_count", default="all", choices=("all", "first"),
                   help="with no --goal: all of each seed's suggested goals, or the first only")
    p.add_argument("--localizer", default=MissionConfig.localizer, choices=LOCALIZERS)
    p.add_argument("--plan-time", type=float, default=MissionConfig.plan_time_s)
    p.add_argument("--plan-budget", default=MissionConfig.plan_budget, choices=PLAN_BUDGETS,
                   help="count --plan-time in motion checks (deterministic) or in seconds")
    p.add_argument("--max-sim", type=float, default=900.0)
    p.add_argument("--json", action="store_true", help="(output is always JSON)")


def register(subparsers: argparse._SubParsersAction) -> None:
    group = bench_subparsers(subparsers)
    p = group.add_parser("mission", help="real-time factor of the whole mission loop")
    _common(p, 1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--map", dest="map_kind", default=MissionConfig.map_kind, choices=MAP_KINDS)
    p.add_argument("--repeat", type=int, default=3)
    p.set_defaults(func=_speed)
    p = group.add_parser("mission-recovery", help="same seeds with and without recovery")
    _common(p, 3)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3],
                   help="seeds to run (hand-picked: tuning seeds); see --eval-seeds")
    p.add_argument("--eval-seeds", type=int, default=None, metavar="N",
                   help="run evaluation seeds 0..N-1 of the stream 'bench mission-recovery/"
                        "site<S>' (server/autonomy/seeds.py) instead of --seeds")
    p.set_defaults(func=_recovery)
    p = group.add_parser("mission-local", help="global-map vs local-only mission, same goals")
    _common(p, 1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--optimize", action="store_true",
                   help="plan with the whole --plan-time (ABIT* keeps improving the path) "
                        "instead of stopping at the first solution; as the paper's planner ran")
    p.set_defaults(func=_local)


def _run(args: argparse.Namespace, **over: Any) -> dict[str, Any]:
    from server.sim.mission_world import open_sim_world  # pybullet: only when a mission runs

    goals = None if not args.goal else [parse_goal(g) for g in args.goal]
    if goals is None and getattr(args, "goal_count", "all") == "first":
        from server.sim.sites import generate_site  # open3d, trimesh: only to draw goals

        site = generate_site(args.site, over.get("seed", 0), args.size)
        if site.mission is not None and site.mission.goals:
            gx, gy = site.mission.goals[0]
            goals = [(float(gx), float(gy))]
    kw: dict[str, Any] = {"site_id": args.site, "size_m": args.size, "goals": goals,
                          "localizer": args.localizer, "plan_time_s": args.plan_time,
                          "plan_budget": args.plan_budget, "max_sim_s": args.max_sim}
    kw.update(over)
    res = run_mission(MissionConfig(**kw), open_sim_world).to_dict()
    out = {k: res.get(k) for k in SUMMARY_KEYS}
    out["seed"], out["map_kind"], out["recovery"] = kw.get("seed", 0), \
        kw.get("map_kind", "global"), kw.get("recovery", True)
    out["events"] = [e["kind"] for e in res.get("events", [])]
    return out


def _speed(args: argparse.Namespace) -> int:
    load_start = [round(x, 2) for x in os.getloadavg()]
    runs = [_run(args, seed=args.seed, map_kind=args.map_kind) for _ in range(args.repeat)]
    rtf = [r["realtime_factor"] for r in runs if r["realtime_factor"] is not None]
    print(json.dumps({
        "bench": "mission", "site": args.site, "seed": args.seed, "map_kind": args.map_kind,
        "localizer": args.localizer, "repeat": args.repeat,
        "realtime_factor_median": statistics.median(rtf) if rtf else None,
        "realtime_factor_runs": rtf,
        "realtime_factor_cpu_runs": [r["realtime_factor_cpu"] for r in runs],
        "load_start_1_5_15": load_start,  # the provenance block has the load at the end
        "runs": runs, **_stamp(args, [args.seed])}, indent=2, default=str))
    return 0


def recovery_seeds(args: argparse.Namespace) -> list[int]:
    """The seeds of ``bench mission-recovery``: ``--eval-seeds N`` evaluation seeds of its
    stream, else ``--seeds`` as given."""
    if args.eval_seeds is None:
        return list(args.seeds)
    if args.eval_seeds < 1:
        raise InvalidInput(f"--eval-seeds must be >= 1, got {args.eval_seeds}")
    return protocol_seeds("evaluation", f"bench mission-recovery/site{args.site}",
                          args.eval_seeds)


def _stamp(args: argparse.Namespace, seeds: list[int]) -> dict[str, Any]:
    """The keys every evaluation benchmark adds: its seeds' kind and its provenance."""
    return {"seeds_kind": seeds_kind(seeds),
            "provenance": provenance(getattr(args, "command_line", None))}


def _recovery(args: argparse.Namespace) -> int:
    pairs: list[dict[str, Any]] = []
    seeds = recovery_seeds(args)
    for seed in seeds:
        off = _run(args, seed=seed, recovery=False)
        on = _run(args, seed=seed, recovery=True)
        pairs.append({"seed": seed, "no_recovery": off, "recovery": on})
    ended = [p for p in pairs if p["no_recovery"]["status"] == "failed"
             and p["no_recovery"]["failure_class"] in SNAG_KINDS]
    saved = [p for p in ended if p["recovery"]["status"] == "completed"]
    print(json.dumps({
        "bench": "mission-recovery", "site": args.site, "seeds": seeds,
        "snag_ended_without_recovery": len(ended), "completed_with_recovery": len(saved),
        "fraction_saved": len(saved) / len(ended) if ended else None,
        "pairs": pairs, **_stamp(args, seeds)}, indent=2, default=str))
    return 0


def _local(args: argparse.Namespace) -> int:
    first = not args.optimize
    g = _run(args, seed=args.seed, map_kind="global", plan_stop_at_first=first)
    loc = _run(args, seed=args.seed, map_kind="local", plan_stop_at_first=first)
    print(json.dumps({
        "bench": "mission-local", "site": args.site, "seed": args.seed,
        "plan_stop_at_first": first,
        "global": g, "local": loc,
        "rot_distance_ratio_local_over_global":
            (loc["rot_distance_m"] / g["rot_distance_m"]) if g["rot_distance_m"] else None,
        **_stamp(args, [args.seed]),
    }, indent=2, default=str))
    return 0
