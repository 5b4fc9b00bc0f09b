"""``rover mission run``: one simulated mission with the full autonomy stack.

    rover mission run --site N [--seed S] [--goal x,y ...] [--modes 1|2] [--single-mode active|passive]
        [--map global|local] [--localizer slam|truth] [--recovery/--no-recovery]
        [--interventions/--no-interventions] [--out DIR] [--json]

No --goal uses the site's suggested goals. With --no-recovery the mission has the paper's
semantics, as a campaign trial with recovery off: at a failure the field team's intervention is
simulated and the mission goes on (``server.mission.intervention``); --no-interventions ends it
at the first failure instead. --out DIR gets run.mcap, summary.json and the
Fig. 5-style figures (path.png, wheel4_height.png).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from server.autonomy.errors import InvalidInput
from server.mission import run_mission
from server.mission.config import LOCALIZERS, MAP_KINDS, MissionConfig
from server.mission.intervention import interventions_for
from server.mission.plan_options import MODE_COSTS, MODES, PLAN_BUDGETS, PLANNERS, SINGLE_MODES

JSON_KEYS = ("status", "distance_m", "rot_distance_m", "rmse_wheel_contact_m", "failures",
             "recoveries", "energy_kj_per_m", "wall_s")


def parse_goal(text: str) -> tuple[float, float]:
    """"x,y" in metres -> (x, y)."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise InvalidInput(f"--goal takes x,y in metres (e.g. --goal 12.5,20), got {text!r}"
                           ) from None
    return x, y


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("mission", help="run simulated missions")
    sub = p.add_subparsers(dest="mission_command", required=True)
    r = sub.add_parser("run", help="run one mission on a generated site")
    r.add_argument("--site", type=int, required=True, choices=(1, 2, 3))
    r.add_argument("--seed", type=int, default=MissionConfig.seed)
    r.add_argument("--size", type=float, default=MissionConfig.size_m, help="site side (m)")
    r.add_argument("--goal", action="append", default=None, metavar="X,Y",
                   help="goal in metres; repeat for several (default: the site's goals)")
    add_plan_options(r, time_flag="--plan-time")
    r.add_argument("--map", dest="map_kind", default=MissionConfig.map_kind, choices=MAP_KINDS)
    r.add_argument("--localizer", default=MissionConfig.localizer, choices=LOCALIZERS)
    r.add_argument("--recovery", action=argparse.BooleanOptionalAction,
                   default=MissionConfig.recovery)
    r.add_argument("--interventions", action=argparse.BooleanOptionalAction, default=None,
                   help="simulate the field team's intervention at a failure and go on "
                        "(default: on exactly when --no-recovery, the paper's semantics)")
    r.add_argument("--max-sim", type=float, default=MissionConfig.max_sim_s,
                   help="sim-time limit (s)")
    r.add_argument("--out", type=Path, default=None, help="folder for log, summary, figures")
    r.add_argument("--json", action="store_true", help="print the full JSON result")
    r.set_defaults(func=_run)


def add_plan_options(p: argparse.ArgumentParser, time_flag: str) -> None:
    """The plan options (``PlanOptions``: defaults and choices) as CLI flags."""
    d = MissionConfig
    p.add_argument("--modes", type=int, default=d.modes, choices=MODES,
                   help="1 one mode (--single-mode), 2 both (the planner picks per pose)")
    p.add_argument("--single-mode", default=d.single_mode, choices=SINGLE_MODES,
                   help="the mode of a --modes 1 plan: active suspension throughout "
                        "(the paper's single-mode trials) or locked limbs only")
    p.add_argument("--planner", default=d.planner, choices=PLANNERS)
    p.add_argument(time_flag, dest="plan_time", type=float, default=d.plan_time_s,
                   help=f"planner budget per leg (s, default {d.plan_time_s:g})")
    p.add_argument("--plan-budget", default=d.plan_budget, choices=PLAN_BUDGETS,
                   help="count the budget in motion checks (200 per s: same seed, same path "
                        "on any machine) or in wall-clock seconds")
    p.add_argument("--mode-cost", default=d.mode_cost, choices=MODE_COSTS,
                   help="how a metre in each mode is weighed: the fixed active-suspension "
                        "factor, or the learned energy per metre by mode and terrain class")
    p.add_argument("--stop-at-first", action=argparse.BooleanOptionalAction,
                   default=d.plan_stop_at_first,
                   help="end each leg at its first solution (--no-stop-at-first: use the "
                        "whole budget to improve it)")


def config_from_args(args: argparse.Namespace) -> MissionConfig:
    goals = None if not args.goal else [parse_goal(g) for g in args.goal]
    return MissionConfig(site_id=args.site, seed=args.seed, size_m=args.size, goals=goals,
                         modes=args.modes, single_mode=args.single_mode, map_kind=args.map_kind, localizer=args.localizer,
                         recovery=args.recovery, planner=args.planner,
                         plan_time_s=args.plan_time, plan_budget=args.plan_budget,
                         plan_stop_at_first=args.stop_at_first, mode_cost=args.mode_cost,
                         max_sim_s=args.max_sim, out_dir=args.out,
                         operator_interventions=(interventions_for(args.recovery)
                                                 if args.interventions is None
                                                 else args.interventions))


def _run(args: argparse.Namespace) -> int:
    from server.sim.mission_world import open_sim_world  # pybullet: only when a mission runs

    cfg = config_from_args(args)
    cfg.validate()
    result = run_mission(cfg, open_sim_world)
    if cfg.out_dir is not None:
        from server.campaign.mission_figures import plot_mission  # matplotlib: figures only

        goals = [(float(g[0]), float(g[1])) for g in result.trace.get("goals", [])]
        plot_mission(result.trace, result.plans, goals, cfg.out_dir,
                     title=f"site {cfg.site_id} seed {cfg.seed}")
    out = result.to_dict()
    if args.json:
        print(json.dumps(out, indent=2, default=str))
    else:
        print(json.dumps({k: out.get(k) for k in JSON_KEYS}, default=str))
    return 0 if result.status == "completed" else 1
