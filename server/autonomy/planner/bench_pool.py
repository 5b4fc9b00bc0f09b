"""Run planner-benchmark plans in worker processes (``rover bench planner --workers N``).

Each worker is a spawned process that loads the maps it needs from their folders (once),
takes (planner, query) tasks from a shared queue, plans each one with ``plan_row`` and
sends the row back. Like ``worker.py`` it ends with ``os._exit(0)``, so OMPL's crash at
interpreter exit cannot happen; a worker that dies anyway (a C++ crash mid-plan) loses only
the task it was on, which is reported as a failed row with the worker's exit code.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue as queue_mod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.planner.benchmark import Query, plan_row
from server.autonomy.planner.planner import Planner
from server.autonomy.terrain_map import TerrainMap


def _worker(tasks: Any, results: Any, map_dirs: dict[str, str], time_s: float, seed: int, modes: int) -> None:
    try:
        planners: dict[str, Planner] = {}
        while True:
            task = tasks.get()
            if task is None:
                break
            task_id, name, index, qd = task
            q = Query(qd["map_name"], tuple(qd["start"]), tuple(qd["goal"]))
            results.put(("start", task_id, os.getpid()))
            if q.map_name not in planners:
                planners[q.map_name] = Planner(TerrainMap.load(map_dirs[q.map_name]))
            results.put(("row", task_id, plan_row(planners[q.map_name], name, index, q, time_s, seed, modes)))
    finally:
        results.put(("done", -1, os.getpid()))
        results.close()
        results.join_thread()  # flush the queue's feeder thread before the hard exit
        os._exit(0)


def run_in_workers(
    map_dirs: Mapping[str, str | Path],
    queries: Sequence[Query],
    planner_names: Sequence[str],
    time_s: float,
    seed: int,
    modes: int = 2,
    workers: int = 2,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Plan every query with every planner on ``workers`` processes; rows in task order.

    Args:
        map_dirs: TerrainMap folder of each ``Query.map_name``.
        queries, planner_names, time_s, seed, modes: As ``run_planner_benchmark`` (query i
            is planned with OMPL seed ``seed + i``).
        workers: Worker processes (>= 1).
        progress: Called with each finished row.

    Raises:
        InvalidInput: workers < 1, or a query's map has no folder.
    """
    if workers < 1:
        raise InvalidInput(f"workers must be >= 1, got {workers}")
    missing = sorted({q.map_name for q in queries} - set(map_dirs))
    if missing:
        raise InvalidInput(f"no map folder for {missing}; pass one per query map")
    ctx: Any = mp.get_context("spawn")
    tasks, results = ctx.Queue(), ctx.Queue()
    order = [(name, i, q) for name in planner_names for i, q in enumerate(queries)]
    for task_id, (name, i, q) in enumerate(order):
        tasks.put((task_id, name, i, asdict(q)))
    n_workers = min(workers, max(1, len(order)))
    for _ in range(n_workers):
        tasks.put(None)
    dirs = {k: str(v) for k, v in map_dirs.items()}
    procs = [ctx.Process(target=_worker, args=(tasks, results, dirs, time_s, seed, modes), daemon=True)
             for _ in range(n_workers)]
    for p in procs:
        p.start()
    rows: dict[int, dict[str, Any]] = {}
    running: dict[int, int] = {}  # pid -> task id
    finished: set[int] = set()
    while len(finished) < n_workers:
        try:
            kind, task_id, payload = results.get(timeout=5.0)
        except queue_mod.Empty:
            for p in procs:
                if p.exitcode is not None and p.pid is not None and p.pid not in finished:
                    finished.add(p.pid)
                    if p.pid in running:
                        t = running.pop(p.pid)
                        rows[t] = _crashed_row(order[t], p.exitcode)
            continue
        if kind == "start":
            running[payload] = task_id
        elif kind == "row":
            rows[task_id] = payload
            running = {pid: t for pid, t in running.items() if t != task_id}
            if progress is not None:
                progress(payload)
        else:
            finished.add(payload)
    for p in procs:
        p.join(timeout=10.0)
    return [rows.get(t, _crashed_row(order[t], None)) for t in range(len(order))]


def _crashed_row(task: tuple[str, int, Query], exitcode: int | None) -> dict[str, Any]:
    name, i, q = task
    return {
        "planner": name, "map": q.map_name, "query": i, "start": q.start, "goal": q.goal,
        "success": False, "first_solution_s": None, "cost_1s": None, "cost_10s": None,
        "motions_checked": 0, "motions_to_first_solution": None, "wall_s": None, "error": f"worker died (exit code {exitcode})",
    }
