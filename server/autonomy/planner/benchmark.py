"""Planner benchmark: feasible queries per map, every planner under the same checkers.

``pick_queries`` draws start/goal pairs 15-25 m apart whose endpoints both settle, from a
seed. ``run_planner_benchmark`` plans each query with each planner for ``time_s`` and
reports, per planner, the success rate, the median first-solution time, the median best
cost after 1 s and after 10 s (after ``time_s`` if that is shorter), and the median number
of motions checked. Unsolved queries count as +inf in the medians (None if the median is).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from server.autonomy.errors import EuropaNavError, InvalidInput
from server.autonomy.path import PlannedPath
from server.autonomy.planner.planner import Planner


@dataclass(frozen=True)
class Query:
    """One planning query: start (x, y, yaw) and goal (x, y) in G (m, rad)."""

    map_name: str
    start: tuple[float, float, float]
    goal: tuple[float, float]


def pick_queries(
    planner: Planner, map_name: str, n: int, seed: int,
    min_dist_m: float = 15.0, max_dist_m: float = 25.0, margin_m: float = 1.5, max_tries: int = 4000,
) -> list[Query]:
    """``n`` queries whose start and goal both settle (modes=2) and lie 15-25 m apart."""
    rng = np.random.default_rng(seed)
    (x0, y0), (x1, y1) = planner.bounds_xy
    lo = np.array([x0 + margin_m, y0 + margin_m])
    hi = np.array([x1 - margin_m, y1 - margin_m])
    if np.any(hi - lo < min_dist_m / np.sqrt(2)):
        raise InvalidInput(f"map {map_name} is too small for {min_dist_m:g}-{max_dist_m:g} m queries")
    out: list[Query] = []
    for _ in range(max_tries):
        if len(out) == n:
            break
        s = rng.uniform(lo, hi)
        ang = rng.uniform(-np.pi, np.pi)
        d = rng.uniform(min_dist_m, max_dist_m)
        g = s + d * np.array([np.cos(ang), np.sin(ang)])
        if np.any(g < lo) or np.any(g > hi):
            continue
        yaw = float(rng.uniform(-np.pi, np.pi))
        res = planner.settler.settle(np.array([s[0], g[0], g[0], g[0], g[0]]),
                                     np.array([s[1], g[1], g[1], g[1], g[1]]),
                                     np.array([yaw, 0.0, np.pi / 2, np.pi, -np.pi / 2]))
        if res.ok[0] and res.ok[1:].any():
            out.append(Query(map_name, (float(s[0]), float(s[1]), yaw), (float(g[0]), float(g[1]))))
    if len(out) < n:
        raise InvalidInput(f"found only {len(out)} of {n} feasible queries on {map_name}")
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


def run_planner_benchmark(
    planners: dict[str, Planner], queries: Sequence[Query], planner_names: Sequence[str],
    time_s: float, seed: int, modes: int = 2, progress: Any = None,
) -> dict[str, Any]:
    """Plan every query with every planner; per-planner summary and per-query rows."""
    rows: list[dict[str, Any]] = []
    for name in planner_names:
        for i, q in enumerate(queries):
            t0 = time.perf_counter()
            try:
                path = planners[q.map_name].plan(q.start, [q.goal], planner=name, time_s=time_s,
                                                 modes=modes, seed=seed + i)
                err = ""
            except EuropaNavError as exc:
                path, err = None, f"{type(exc).__name__}: {exc}"
            row = {
                "planner": name, "map": q.map_name, "query": i, "start": q.start, "goal": q.goal,
                "success": bool(path is not None and path.status == "exact"),
                "first_solution_s": None if path is None else path.first_solution_s,
                "cost_1s": None if path is None else _finite(cost_at(path, 1.0)),
                "cost_10s": None if path is None else _finite(cost_at(path, 10.0)),
                "motions_checked": 0 if path is None else int(path.counters.get("motions_checked", 0)),
                "wall_s": time.perf_counter() - t0, "error": err,
            }
            rows.append(row)
            if progress is not None:
                progress(row)
    summary: dict[str, Any] = {}
    for name in planner_names:
        mine = [r for r in rows if r["planner"] == name]
        inf = float("inf")
        summary[name] = {
            "queries": len(mine),
            "success_rate": sum(r["success"] for r in mine) / max(1, len(mine)),
            "median_first_solution_s": _median([r["first_solution_s"] if r["first_solution_s"] is not None else inf for r in mine]),
            "median_cost_1s": _median([r["cost_1s"] if r["cost_1s"] is not None else inf for r in mine]),
            "median_cost_10s": _median([r["cost_10s"] if r["cost_10s"] is not None else inf for r in mine]),
            "median_motions_checked": float(statistics.median([r["motions_checked"] for r in mine])) if mine else None,
        }
    return {"planners": summary, "rows": rows}


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None
