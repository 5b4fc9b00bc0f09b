"""Diagnose a mission's replan after a keep-out: where its time goes, stage by stage.

Run from the repository root:

    python scripts/replan_keepout_diag.py --site 2 [--goals 5,9] [--count 10] [--json]

Replays ``rover bench api-plan``'s replan part (the same goals, drawn by the bench's own
``draw_goals``; the same keep-out at the front-left wheel halfway along the first plan; the
same back-off and shrink) with the mission's plan function (``make_plan_fn``), and times each
stage of the replan's ``Planner.plan``: the endpoint checks, each ABIT* solve (its motions and
its sampled states, whether a warm start seeded it), the lattice seed (graph load, keep-out patch, node modes,
search) and the patched stand layer; then the same replan without the keep-out (is it the
keep-out or the terrain that boxes the start in?). ``--goals`` picks goal indices (default: all
``--count``). Prints one block per goal (or JSON with ``--json``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


from server.autonomy.errors import EuropaNavError  # noqa: E402
from server.autonomy.recovery import RecoveryParams  # noqa: E402
from server.autonomy.rover_spec import DEFAULT_SPEC  # noqa: E402
from server.cli.bench_api_plan_cmd import draw_goals, keep_out_case  # noqa: E402
from server.mission.config import MissionConfig  # noqa: E402
from server.mission.plan_fn import make_plan_fn  # noqa: E402


class Stages:
    """Wall time and call count per instrumented function, with a log of the slow calls."""

    def __init__(self) -> None:
        self.totals: dict[str, list[float]] = {}
        self.log: list[dict[str, Any]] = []
        self.recording = False

    def wrap(self, owner: Any, name: str, label: str, note: Callable[..., dict[str, Any]] | None = None) -> None:
        fn = getattr(owner, name)

        def timed(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            out = fn(*a, **k)
            dt = time.perf_counter() - t0
            if self.recording:
                tot = self.totals.setdefault(label, [0.0, 0])
                tot[0] += dt
                tot[1] += 1
                row = {"stage": label, "s": round(dt, 3)}
                if note is not None:
                    row.update(note(out, *a, **k))
                self.log.append(row)
            return out

        setattr(owner, name, timed)


def _instrument() -> Stages:
    from server.autonomy.planner import lattice_seed as ls
    from server.autonomy.planner import planner as pl
    from server.autonomy.planner import stand_layer as sl

    st = Stages()

    def leg_note(out: Any, *a: Any, **k: Any) -> dict[str, Any]:
        warm = k.get("warm_start", a[10] if len(a) > 10 else None)  # a[0] is the Planner
        return {"exact": out.exact, "motions": out.motions, "plan_time_s": round(out.plan_time_s, 3),
                "warm_start": warm is not None, "samples": out.samples, "start": [round(v, 3) for v in a[1]],
                "goal": [round(v, 3) for v in a[2]]}

    st.wrap(pl.Planner, "_solve_leg", "abit_solve", leg_note)
    st.wrap(pl.Planner, "_lattice_retry", "lattice_retry",
            lambda out, *a, **k: {"exact": out.exact, "lattice": out.lattice})
    st.wrap(pl, "settle_endpoint", "endpoint")
    st.wrap(pl, "lattice_seed", "lattice_seed",
            lambda out, *a, **k: {"chain_states": None if out is None else len(out)})
    st.wrap(ls.LatticeGraphs, "get", "graph_get",
            lambda out, *a, **k: {"nodes": out.node_count, "edges": out.edge_count})
    st.wrap(ls.LatticeGraphs, "patched", "graph_patch",
            lambda out, *a, **k: {"edges_after": out.edge_count, "edges_before": a[1].edge_count})
    st.wrap(ls.LatticeGraphs, "active", "graph_node_modes")
    st.wrap(ls, "search", "graph_search",
            lambda out, *a, **k: {"found": out is not None, "motions_so_far": a[2].motions_checked})
    st.wrap(ls, "_route", "graph_dijkstra_and_goal_join")
    st.wrap(pl, "stand_layer_for", "stand_layer")
    st.wrap(sl, "patch_for_keep_outs", "stand_layer_patch")
    return st


def replay(site_id: int, site_seed: int, size_m: float, picks: list[int], count: int) -> list[dict[str, Any]]:
    from server.sim.site_map import load_or_build_site_map  # the simulator's map
    from server.sim.sites.generate import generate_site

    site = generate_site(site_id, site_seed, size_m)
    assert site.mission is not None
    start = tuple(float(v) for v in site.mission.start)
    goals = draw_goals(site, "evaluation", count, 8.0, 15.0)
    tmap = load_or_build_site_map(site_id, site_seed, size_m)
    spec, params = DEFAULT_SPEC, RecoveryParams()
    stages = _instrument()
    cfg = MissionConfig(site_id=site_id, seed=site_seed)
    plan = make_plan_fn(spec, cfg)
    plan_free = make_plan_fn(spec, cfg)  # its own Planner and counter: the bench's seeds stay
    out = []
    for k, goal in enumerate(goals):
        if k > max(picks):
            break  # every earlier goal is replayed: the plan function's counter seeds each plan as in the bench
        row: dict[str, Any] = {"index": k, "goal": list(goal)}
        try:
            first = plan(tmap, start, goal, ())
        except EuropaNavError as exc:
            row["first"] = f"error: {exc}"
            out.append(row)
            continue
        row["first"] = first.status
        if first.status != "exact" or len(first.poses) < 4:
            out.append(row)
            continue
        back, shrunk = keep_out_case(spec, params, first)
        kos = () if shrunk is None else (shrunk,)
        row["keep_out"] = None if shrunk is None else shrunk.to_dict()
        row["replan_start"] = [round(back.x, 3), round(back.y, 3), round(back.yaw, 3)]
        stages.log, stages.totals, stages.recording = [], {}, True
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            again = plan(tmap, (back.x, back.y, back.yaw), goal, kos)
            row.update(replan=again.status, reason=again.reason,
                       motions_checked=again.counters.get("motions_checked"))
        except EuropaNavError as exc:
            row["replan"] = f"error: {exc}"
        row["replan_s"] = round(time.perf_counter() - t0, 3)
        row["replan_cpu_s"] = round(time.process_time() - c0, 3)  # CPU: comparable on a loaded machine
        stages.recording = False
        try:  # the same replan without the keep-out: does the keep-out (or the terrain) box it in?
            row["without_keep_out"] = plan_free(tmap, (back.x, back.y, back.yaw), goal, ()).status
        except EuropaNavError as exc:
            row["without_keep_out"] = f"error: {exc}"
        row["stages"] = {n: {"s": round(v[0], 3), "calls": int(v[1])} for n, v in stages.totals.items()}
        row["log"] = stages.log
        out.append(row)
    return [r for r in out if r["index"] in picks]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--site", type=int, default=2)
    ap.add_argument("--site-seed", type=int, default=0)
    ap.add_argument("--size-m", type=float, default=40.0)
    ap.add_argument("--count", type=int, default=10, help="goals drawn (as the bench's --goals)")
    ap.add_argument("--goals", default="", help="comma-separated goal indices (default all)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    picks = [int(s) for s in args.goals.split(",") if s.strip()] or list(range(args.count))
    rows = replay(args.site, args.site_seed, args.size_m, picks, args.count)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for r in rows:
        print(f"goal {r['index']} {r['goal']}: first {r['first']}, replan {r.get('replan')} in "
              f"{r.get('replan_s')} s ({r.get('replan_cpu_s')} CPU s), start {r.get('replan_start')}, keep-out {r.get('keep_out')}; "
              f"the same replan without the keep-out: {r.get('without_keep_out')}")
        if r.get("reason"):
            print(f"   reason: {r['reason']}")
        for name, v in (r.get("stages") or {}).items():
            print(f"   {name:30s} {v['s']:8.3f} s  x{v['calls']}")
        for e in r.get("log") or []:
            if e["s"] >= 0.2 or e["stage"] in ("abit_solve", "lattice_retry"):
                print("     ", e)
    return 0


if __name__ == "__main__":
    import os

    rc = main()
    sys.stdout.flush()
    os._exit(rc)  # ompl can crash at interpreter exit
