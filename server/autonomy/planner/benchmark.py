"""Planner benchmark: feasible queries per map, every planner under the same checkers.

``pick_queries`` draws, from a seed, start/goal pairs 15-25 m apart that are connected in a
coarse traversability graph (settled grid poses and valid motions, see ``traversability``). ``run_planner_benchmark`` plans each query with each planner for ``time_s`` and
reports, per planner, the success rate, the median first-solution time, the median best
cost after 1 s and after 10 s (after ``time_s`` if that is shorter), and the median number
of motions checked (in the whole run, and up to the first solution). Unsolved queries count as +inf in the medians (None if the median is).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from server.autonomy.errors import EuropaNavError, InvalidInput
from server.autonomy.mode_policy import DEFAULT_MODES, DEFAULT_SINGLE_MODE
from server.autonomy.path import PlannedPath
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.planner import Planner
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.traversability import (
    GraphConfig,
    TraversabilityGraph,
    build_traversability_graph,
)


@dataclass(frozen=True)
class Query:
    """One planning query: start (x, y, yaw) and goal (x, y, yaw) in G (m, rad)."""

    map_name: str
    start: tuple[float, float, float]
    goal: tuple[float, float, float]


def feasibility_graph(planner: Planner, modes: int = DEFAULT_MODES, config: GraphConfig | None = None,
                      single_mode: str = DEFAULT_SINGLE_MODE) -> TraversabilityGraph:
    """The traversability graph of ``planner``'s map under its own settle and motion rules."""
    validity = StateValidity(planner.settler, modes, single_mode=single_mode)
    checker = MotionChecker(planner.settler, modes, planner.motion_config, single_mode=single_mode)
    return build_traversability_graph(validity, checker, planner.bounds_xy, config)


def pick_queries(
    planner: Planner, map_name: str, n: int, seed: int,
    min_dist_m: float = 15.0, max_dist_m: float = 25.0, modes: int = 2,
    graph: TraversabilityGraph | None = None, max_tries: int = 2000,
) -> list[Query]:
    """``n`` feasible queries: both ends settle, ``min_dist_m``-``max_dist_m`` apart, connected.

    Feasibility is decided by the coarse traversability graph (``traversability``), built
    with the planner's own settle and motion checkers but no OMPL planner: the start is a
    graph node (seeded draw), the goal a node reachable from it along valid motions, with
    the reachable yaw closest to the start-to-goal direction. Starts are distinct.

    Raises:
        InvalidInput: bad arguments, or fewer than ``n`` feasible queries exist.
    """
    if n < 0 or not 0 <= min_dist_m <= max_dist_m:
        raise InvalidInput(f"need n >= 0 and 0 <= min_dist_m <= max_dist_m, got {n}, {min_dist_m}, {max_dist_m}")
    g = graph if graph is not None else feasibility_graph(planner, modes)
    rng = np.random.default_rng(seed)
    xy = g.poses[:, :2]
    out: list[Query] = []
    used: set[tuple[float, float]] = set()
    for s in rng.permutation(g.node_count)[:max_tries].tolist():
        if len(out) == n:
            break
        sx, sy, syaw = (float(v) for v in g.poses[s])
        if (sx, sy) in used:
            continue
        reach = g.reachable_from(s)
        d = np.hypot(xy[reach, 0] - sx, xy[reach, 1] - sy)
        cand = reach[(d >= min_dist_m) & (d <= max_dist_m)]
        if cand.size == 0:
            continue
        gx, gy = (float(v) for v in xy[int(rng.choice(cand))])
        at_goal = cand[(xy[cand, 0] == gx) & (xy[cand, 1] == gy)]
        heading = np.arctan2(gy - sy, gx - sx)
        off = np.abs(np.angle(np.exp(1j * (g.poses[at_goal, 2] - heading))))
        gyaw = float(g.poses[int(at_goal[int(np.argmin(off))]), 2])
        used.add((sx, sy))
        out.append(Query(map_name, (sx, sy, syaw), (gx, gy, gyaw)))
    if len(out) < n:
        raise InvalidInput(f"found only {len(out)} of {n} connected {min_dist_m:g}-{max_dist_m:g} m "
                           f"queries on {map_name}; ask for fewer or shorter queries")
    return out


def cost_at(path: PlannedPath, t_s: float) -> float:
    """Best solution cost reached by time ``t_s`` (inf if none)."""
    best = float("inf")
    for t, c in path.history:
        if t <= t_s:
            best = min(best, c)
    return best


def _median(values: Sequence[float]) -> float | None:
    """Median with unsolved entries as +inf; None when the median itself is unsolved."""
    if not values:
        return None
    m = statistics.median(sorted(values))
    return float(m) if np.isfinite(m) else None


def plan_row(
    planner: Planner, name: str, index: int, query: Query, time_s: float, seed: int, modes: int = 2,
) -> dict[str, Any]:
    """Plan one query with one planner (OMPL seed ``seed + index``); its benchmark row."""
    t0 = time.perf_counter()
    try:
        path = planner.plan(query.start, [query.goal], planner=name, time_s=time_s, modes=modes,
                            seed=seed + index)
        err = ""
    except EuropaNavError as exc:
        path, err = None, f"{type(exc).__name__}: {exc}"
    return {
        "planner": name, "map": query.map_name, "query": index, "start": query.start, "goal": query.goal,
        "success": bool(path is not None and path.status == "exact"),
        "first_solution_s": None if path is None else path.first_solution_s,
        "cost_1s": None if path is None else _finite(cost_at(path, 1.0)),
        "cost_10s": None if path is None else _finite(cost_at(path, 10.0)),
        "motions_checked": 0 if path is None else int(path.counters.get("motions_checked", 0)),
        "motions_to_first_solution": None if path is None else path.counters.get("motions_to_first_solution"),
        "wall_s": time.perf_counter() - t0, "error": err,
    }


def summarize(rows: Sequence[dict[str, Any]], planner_names: Sequence[str]) -> dict[str, Any]:
    """Per-planner success rate and medians (unsolved = +inf; None when the median is)."""
    summary: dict[str, Any] = {}
    inf = float("inf")
    for name in planner_names:
        mine = [r for r in rows if r["planner"] == name]
        summary[name] = {
            "queries": len(mine),
            "success_rate": sum(r["success"] for r in mine) / max(1, len(mine)),
            "median_first_solution_s": _median([r["first_solution_s"] if r["first_solution_s"] is not None else inf for r in mine]),
            "median_cost_1s": _median([r["cost_1s"] if r["cost_1s"] is not None else inf for r in mine]),
            "median_cost_10s": _median([r["cost_10s"] if r["cost_10s"] is not None else inf for r in mine]),
            "median_motions_checked": float(statistics.median([r["motions_checked"] for r in mine])) if mine else None,
            "median_motions_to_first_solution": _median([
                r["motions_to_first_solution"] if r.get("motions_to_first_solution") is not None else inf
                for r in mine]),
        }
    return summary


def quality_and_pairs(rows: Sequence[dict[str, Any]], planner_names: Sequence[str],
                      pair: tuple[str, str] = ("abitstar", "bitstar")) -> dict[str, Any]:
    """Cost ratios against the best any planner found, and a paired motion-count comparison.

    - ``cost_1s_ratio_to_best``: per planner, the median over queries of its best cost at 1 s
      divided by the lowest final cost (``cost_10s``: at the end of the run's time) any
      planner of the run reached on that query; a query it had not solved by 1 s counts as
      +inf (None when the median is). Queries no planner solved are left out.
    - ``paired_motions_to_first``: over the queries both planners of ``pair`` solved, the
      median motions each checked up to its first solution, how many queries, and on how
      many the first needed fewer (the paper's ABIT* claim).
    """
    best: dict[tuple[str, int], float] = {}
    for r in rows:
        c = r.get("cost_10s")
        if c is not None:
            k = (r["map"], r["query"])
            best[k] = min(best.get(k, float("inf")), float(c))
    ratios: dict[str, Any] = {}
    for name in planner_names:
        vals = []
        for r in rows:
            k = (r["map"], r["query"])
            if r["planner"] != name or k not in best:
                continue
            vals.append(float(r["cost_1s"]) / best[k] if r.get("cost_1s") is not None else float("inf"))
        ratios[name] = {"queries": len(vals), "median_cost_1s_ratio_to_best": _median(vals)}
    a, b = pair
    first = {(r["planner"], r["map"], r["query"]): r.get("motions_to_first_solution") for r in rows
             if r["success"]}
    both: list[tuple[int, int]] = []
    for (p, m, q), n_a in first.items():
        n_b = first.get((b, m, q))
        if p == a and n_a is not None and n_b is not None:
            both.append((int(n_a), int(n_b)))
    paired = {"planners": list(pair), "queries_both_solved": len(both),
              f"median_{a}": float(statistics.median([x for x, _ in both])) if both else None,
              f"median_{b}": float(statistics.median([y for _, y in both])) if both else None,
              f"{a}_fewer": sum(x < y for x, y in both), f"{b}_fewer": sum(y < x for x, y in both)}
    return {"cost_1s_ratio_to_best": ratios, "paired_motions_to_first": paired}


def run_planner_benchmark(
    planners: dict[str, Planner], queries: Sequence[Query], planner_names: Sequence[str],
    time_s: float, seed: int, modes: int = 2, progress: Any = None,
) -> dict[str, Any]:
    """Plan every query with every planner in this process; summary and per-query rows."""
    rows: list[dict[str, Any]] = []
    for name in planner_names:
        for i, q in enumerate(queries):
            row = plan_row(planners[q.map_name], name, i, q, time_s, seed, modes)
            rows.append(row)
            if progress is not None:
                progress(row)
    return {"planners": summarize(rows, planner_names), "rows": rows}


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None
