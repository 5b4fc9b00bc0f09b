"""``rover bench api-plan``: the operator's plan latency and a mission's replan after a keep-out.

Per site (default 2 and 3, 40 m, the server's site seed 0), ``--goals`` goals 8-15 m from
the site's suggested start, each drawn with the campaign's goal drawing
(``server.sim.sites.goals.pick_goals``) from its own generator seeded by the seed protocol
(``protocol_seed(kind, "bench api-plan/site<S>", k)``, evaluation seeds by default):

- **api**: ``POST /api/v1/plans`` with only the goal (the API's default options and budget)
  against a ``rover serve`` process started for the site (as in production: a separate
  process, its plan worker and map cache), after one warm-up plan to a tuning-seed goal
  (which starts the worker and loads the map; its latency is reported apart). Each
  request's wall latency, HTTP status and plan status.
- **replan**: what a mission does after a snag, in this process with the mission's own plan
  function (``make_plan_fn``, ``MissionConfig`` defaults): plan start -> goal; a keep-out at
  the front-left wheel halfway along the planned path (``keep_out_at_wheel``), the rover
  backed off ``RecoveryParams.backoff_m`` along the path, the keep-out shrunk as the
  navigator shrinks it (``clear_of_rover``); then time the replan from there, and the RSS
  step it causes. ``--compare-copy`` also times the former way (a map copy with the pillar
  written in and a new Planner on it) on the same replan, for the ratio.
- **inproc** (``--inproc``): the API's plan in this process, and the same with
  ``lattice_first`` (the grid's path seeds the planner), goal by goal, for the ratio.

p50/p95 are nearest-rank percentiles over all of a site's requests, failures included.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np

from server.autonomy.errors import EuropaNavError
from server.autonomy.recovery import (
    KeepOut,
    RecoveryParams,
    apply_keep_outs,
    clear_of_rover,
    keep_out_at_wheel,
)
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.seeds import SEED_KINDS, protocol_seed
from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers
from server.cli.bench_api_cmd import percentile, served
from server.mission.config import MissionConfig
from server.mission.plan_fn import make_plan_fn
from server.mission.plan_options import PlanOptions

TARGET_P95_S = 3.0
STREAM = "bench api-plan/site{site}"


def register(subparsers: argparse._SubParsersAction) -> None:
    p = bench_subparsers(subparsers).add_parser(
        "api-plan", help="POST /plans latency and a mission's replan after a keep-out (p50/p95 per site)")
    p.add_argument("--sites", default="2,3", help="comma-separated site ids")
    p.add_argument("--size-m", type=float, default=40.0, help="site side (m)")
    p.add_argument("--site-seed", type=int, default=0, help="site seed (the server's default)")
    p.add_argument("--goals", type=int, default=10, help="goals per site")
    p.add_argument("--seeds-kind", choices=SEED_KINDS, default="evaluation",
                   help="seed protocol kind of the goal draws")
    p.add_argument("--leg-min-m", type=float, default=8.0)
    p.add_argument("--leg-max-m", type=float, default=15.0)
    p.add_argument("--skip", choices=("api", "replan"), action="append", default=[],
                   help="leave a part out (repeatable)")
    p.add_argument("--compare-copy", action="store_true",
                   help="also time each replan the former way (map copy + new Planner)")
    p.add_argument("--inproc", action="store_true",
                   help="also plan each goal in this process with the API's options, with and "
                        "without lattice_first (the ratio)")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_run)


def draw_goals(site: Any, kind: str, count: int, leg_min_m: float, leg_max_m: float) -> list[tuple[float, float]]:
    """Goal k: ``pick_goals(site, default_rng(protocol_seed(kind, stream, k)), 1, ...)``."""
    from server.sim.sites.goals import pick_goals  # the simulator's site: only for this benchmark

    stream = STREAM.format(site=site.site_id)
    return [pick_goals(site, np.random.default_rng(protocol_seed(kind, stream, k)), 1, leg_min_m, leg_max_m)[0]  # type: ignore[arg-type]
            for k in range(count)]


def _summary(latencies: list[float], ok: list[bool]) -> dict[str, Any]:
    return {"n": len(latencies), "ok": int(sum(ok)),
            "p50_s": percentile(latencies, 50) if latencies else None,
            "p95_s": percentile(latencies, 95) if latencies else None,
            "max_s": max(latencies) if latencies else None,
            "pass": bool(latencies) and percentile(latencies, 95) <= TARGET_P95_S}


def _api_part(site_id: int, args: argparse.Namespace, goals: list[tuple[float, float]],
              warm_goal: tuple[float, float]) -> dict[str, Any]:
    rows: list[dict[str, Any]] = []
    with served(site_id, args.size_m, {"ROVER_SEED": str(args.site_seed)}, client_timeout_s=600) as (client, base):

        def post(goal: tuple[float, float], seed: int) -> dict[str, Any]:
            t0 = time.perf_counter()
            r = client.post(f"{base}/api/v1/plans", json={"goals": [{"x": goal[0], "y": goal[1]}], "seed": seed})
            wall = time.perf_counter() - t0
            body = r.json()
            row = {"goal": list(goal), "seed": seed, "http": r.status_code, "latency_s": round(wall, 3)}
            if r.status_code == 200:
                c = body.get("counters") or {}
                row.update(status=body["status"], first_solution_s=body["first_solution_s"],
                           plan_time_s=body["plan_time_s"], motions_checked=c.get("motions_checked"))
            else:
                row["detail"] = str(body.get("detail", body))[:300]
            return row

        warm = post(warm_goal, 0)
        rows = [post(g, k) for k, g in enumerate(goals)]
    lat = [r["latency_s"] for r in rows]
    return {"warmup": warm, "rows": rows,
            **_summary(lat, [r["http"] == 200 and r.get("status") == "exact" for r in rows])}


def keep_out_case(spec: Any, params: RecoveryParams, path: Any) -> tuple[Any, KeepOut | None]:
    """The replan case of a simulated hub snag halfway along ``path`` (a PlannedPath, G):
    the back-off pose ``params.backoff_m`` of path length before the snag, and the keep-out
    at wheel 0 there, shrunk clear of the rover at the back-off pose (None when dropped)."""
    xy = np.array([[p.pose.x, p.pose.y] for p in path.poses])
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    i_event = int(np.searchsorted(along, 0.5 * along[-1]))
    i_back = int(np.searchsorted(along, max(0.0, along[i_event] - params.backoff_m)))
    event, back = path.poses[i_event].pose, path.poses[i_back].pose
    ko = keep_out_at_wheel(spec, params, event, 0, 0.2, 0.0, event.z + params.keep_out_height_m,
                           "hub_snag", [])
    return back, clear_of_rover(spec, ko, back, params.clear_margin_m, params.min_keep_out_radius_m)


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def _replan_part(site_id: int, args: argparse.Namespace, start: tuple[float, float, float],
                 goals: list[tuple[float, float]]) -> dict[str, Any]:
    # The planner (ompl) and the simulator's map: only for this benchmark.
    from server.autonomy.planner import Planner
    from server.sim.site_map import load_or_build_site_map

    spec, params = DEFAULT_SPEC, RecoveryParams()
    tmap = load_or_build_site_map(site_id, args.site_seed, args.size_m)
    cfg = MissionConfig(site_id=site_id, seed=args.site_seed)
    plan = make_plan_fn(spec, cfg)
    rows: list[dict[str, Any]] = []
    for k, goal in enumerate(goals):
        row: dict[str, Any] = {"goal": list(goal)}
        t0 = time.perf_counter()
        try:
            first = plan(tmap, start, goal, ())
        except EuropaNavError as exc:  # a goal the planner refuses: recorded, not a crash
            row.update(first_status="error", detail=str(exc)[:300])
            rows.append(row)
            continue
        row.update(first_status=first.status, first_s=round(time.perf_counter() - t0, 3))
        if first.status != "exact" or len(first.poses) < 4:
            rows.append(row)
            continue
        back, shrunk = keep_out_case(spec, params, first)
        kos = () if shrunk is None else (shrunk,)
        s_back = (back.x, back.y, back.yaw)
        rss0 = _rss_mb()
        t0 = time.perf_counter()
        try:
            again = plan(tmap, s_back, goal, kos)
            row.update(replan_status=again.status)
        except EuropaNavError as exc:  # a start boxed in by the keep-out: recorded
            row.update(replan_status="error", detail=str(exc)[:300])
        row.update(replan_s=round(time.perf_counter() - t0, 3), rss_step_mb=round(_rss_mb() - rss0, 1),
                   keep_out=None if shrunk is None else shrunk.to_dict())
        if args.compare_copy and kos:
            time_s, max_motions = cfg.plan_options().budget()
            t0 = time.perf_counter()
            old = Planner(apply_keep_outs(tmap, kos), spec).plan(
                s_back, [goal], planner=cfg.planner, time_s=time_s, modes=cfg.modes, single_mode=cfg.single_mode,
                stop_at_first=cfg.plan_stop_at_first, seed=cfg.seed * 1000 + 2 * k + 2,
                lattice_fallback=True, max_motions=max_motions)
            row.update(copy_replan_s=round(time.perf_counter() - t0, 3), copy_replan_status=old.status)
        rows.append(row)
    timed = [r for r in rows if "replan_s" in r]
    out = {"rows": rows, **_summary([r["replan_s"] for r in timed],
                                    [r["replan_status"] == "exact" for r in timed]),
           "max_rss_step_mb": max((r["rss_step_mb"] for r in timed), default=None)}
    if args.compare_copy:
        pairs = [(r["replan_s"], r["copy_replan_s"]) for r in timed if "copy_replan_s" in r]
        out["copy_p50_s"] = percentile([b for _, b in pairs], 50) if pairs else None
        out["median_copy_over_patch"] = float(np.median([b / a for a, b in pairs])) if pairs else None
    return out


def _inproc_part(site_id: int, args: argparse.Namespace, start: tuple[float, float, float],
                 goals: list[tuple[float, float]]) -> dict[str, Any]:
    """The API's plan (its default options, as its worker calls the Planner) in this process,
    against the same plan with ``lattice_first``, goal by goal on one Planner (graph held)."""
    # The planner (ompl) and the simulator's map: only for this benchmark.
    from server.autonomy.planner import Planner
    from server.sim.site_map import load_or_build_site_map

    o = PlanOptions()
    time_s, max_motions = o.budget()
    planner = Planner(load_or_build_site_map(site_id, args.site_seed, args.size_m), DEFAULT_SPEC)
    planner.plan(start, [goals[0]], time_s=time_s, max_motions=5, lattice_fallback=True)  # hold the graph
    rows: list[dict[str, Any]] = []
    for k, goal in enumerate(goals):
        row: dict[str, Any] = {"goal": list(goal)}
        for name, first in (("fallback", False), ("lattice_first", True)):
            t0 = time.perf_counter()
            try:
                path = planner.plan(start, [goal], planner=o.planner, time_s=time_s, modes=o.modes,
                                    single_mode=o.single_mode, stop_at_first=o.stop_at_first, seed=k,
                                    lattice_fallback=True, max_motions=max_motions, lattice_first=first)
                status = path.status
            except EuropaNavError as exc:
                status = f"error: {str(exc)[:200]}"
            row[name] = {"s": round(time.perf_counter() - t0, 3), "status": status}
        rows.append(row)
    out: dict[str, Any] = {"rows": rows}
    for name in ("fallback", "lattice_first"):
        out[name] = _summary([r[name]["s"] for r in rows], [r[name]["status"] == "exact" for r in rows])
    out["median_fallback_over_lattice_first"] = float(np.median(
        [r["fallback"]["s"] / max(r["lattice_first"]["s"], 1e-6) for r in rows]))
    return out


def _run(args: argparse.Namespace) -> int:
    from server.sim.sites.generate import generate_site  # the simulator's sites: only here

    sites = [int(s) for s in str(args.sites).split(",") if s.strip()]
    t_start = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    out: dict[str, Any] = {"bench": "api-plan", "size_m": args.size_m, "site_seed": args.site_seed,
                           "seeds_kind": args.seeds_kind, "stream": STREAM, "target_p95_s": TARGET_P95_S,
                           "started_utc": t_start, "load_start": os.getloadavg(), "sites": {}}
    for site_id in sites:
        site = generate_site(site_id, args.site_seed, args.size_m)
        assert site.mission is not None  # a generated site has its suggested mission
        start = tuple(float(v) for v in site.mission.start)
        goals = draw_goals(site, args.seeds_kind, args.goals, args.leg_min_m, args.leg_max_m)
        warm = draw_goals(site, "tuning", 1, args.leg_min_m, args.leg_max_m)[0]
        res: dict[str, Any] = {"start": list(start), "goals": [list(g) for g in goals]}
        if "api" not in args.skip:
            res["api"] = _api_part(site_id, args, goals, warm)
        if "replan" not in args.skip:
            res["replan"] = _replan_part(site_id, args, start, goals)  # type: ignore[arg-type]
        if args.inproc:
            res["inproc"] = _inproc_part(site_id, args, start, goals)  # type: ignore[arg-type]
        out["sites"][str(site_id)] = res
    out["load_end"] = os.getloadavg()
    parts = [p for s in out["sites"].values() for p in (s.get("api"), s.get("replan")) if p]  # inproc: informative
    out["pass"] = bool(parts) and all(p["pass"] for p in parts)
    out["provenance"] = provenance(getattr(args, "command_line", None))
    print(json.dumps(out, indent=2))
    return 0
