"""Run planner-benchmark plans in worker processes (``rover bench planner --workers N``).

Each worker is a serving :class:`server.childproc.Child` that loads the maps it needs from
their folders (once) and answers (planner, query) tasks with ``plan_row``; one parent thread
per worker feeds it tasks from a shared queue. Children end with ``os._exit``, so OMPL's crash
at interpreter exit cannot happen; a worker that dies anyway (a C++ crash mid-plan) or hangs
past the task's time limit loses only the task it was on, which is reported as a failed row
with the worker's exit code, and a fresh worker takes the next task.
"""

from __future__ import annotations

import queue as queue_mod
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from server.autonomy.errors import EuropaNavError, InvalidInput
from server.autonomy.planner.benchmark import Query, plan_row
from server.autonomy.planner.planner import Planner
from server.autonomy.terrain_map import TerrainMap
from server.childproc import (
    Channel,
    Child,
    ChildCrashed,
    ChildError,
    ChildTimeout,
    describe_exit,
    serve,
)

TASK_SLACK_S = 120.0
"""Seconds a task may take beyond three times its planning time (map loading, settling)."""


def _serve_rows(channel: Channel, map_dirs: dict[str, str], time_s: float, seed: int,
                modes: int) -> None:
    """Worker body: answer each (task id, planner, query index, query) with its row."""
    planners: dict[str, Planner] = {}

    def row(task: tuple[int, str, int, dict[str, Any]]) -> dict[str, Any]:
        _, name, index, qd = task
        q = Query(qd["map_name"], tuple(qd["start"]), tuple(qd["goal"]))
        if q.map_name not in planners:
            planners[q.map_name] = Planner(TerrainMap.load(map_dirs[q.map_name]))
        return plan_row(planners[q.map_name], name, index, q, time_s, seed, modes)

    serve(channel, row)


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
        progress: Called with each finished row (in this thread).

    Raises:
        InvalidInput: workers < 1, or a query's map has no folder.
    """
    if workers < 1:
        raise InvalidInput(f"workers must be >= 1, got {workers}")
    missing = sorted({q.map_name for q in queries} - set(map_dirs))
    if missing:
        raise InvalidInput(f"no map folder for {missing}; pass one per query map")
    order = [(name, i, q) for name in planner_names for i, q in enumerate(queries)]
    tasks: queue_mod.Queue[tuple[int, str, int, dict[str, Any]]] = queue_mod.Queue()
    for task_id, (name, i, q) in enumerate(order):
        tasks.put((task_id, name, i, asdict(q)))
    done: queue_mod.Queue[tuple[int, dict[str, Any]] | None] = queue_mod.Queue()
    args = ({k: str(v) for k, v in map_dirs.items()}, time_s, seed, modes)
    limit_s = 3.0 * time_s + TASK_SLACK_S

    def feed() -> None:  # one worker process, restarted after a crash
        child: Child | None = None
        try:
            while True:
                try:
                    task = tasks.get_nowait()
                except queue_mod.Empty:
                    return
                if child is None:
                    child = Child(_serve_rows, args, name="planner benchmark worker",
                                  reraise=(EuropaNavError,))
                    child.start()
                try:
                    row = child.call(task, limit_s)
                except (ChildCrashed, ChildTimeout) as exc:
                    why = (f"worker died ({describe_exit(exc.exitcode)})"
                           if isinstance(exc, ChildCrashed) else
                           f"worker gave no answer within {limit_s:g} s and was killed")
                    row = _failed_row(order[task[0]], why)
                    child.kill()
                    child.close()
                    child = None
                except ChildError as exc:  # the task raised something untyped
                    row = _failed_row(order[task[0]], str(exc))
                except EuropaNavError as exc:  # the map would not load, ...
                    row = _failed_row(order[task[0]], f"{type(exc).__name__}: {exc}")
                done.put((task[0], row))
        finally:
            if child is not None:
                child.stop()
                child.close()
            done.put(None)

    n_workers = min(workers, max(1, len(order)))
    threads = [threading.Thread(target=feed, name=f"bench-worker-{k}", daemon=True)
               for k in range(n_workers)]
    for t in threads:
        t.start()
    rows: dict[int, dict[str, Any]] = {}
    ended = 0
    while ended < n_workers:
        item = done.get()
        if item is None:
            ended += 1
            continue
        rows[item[0]] = item[1]
        if progress is not None:
            progress(item[1])
    for t in threads:
        t.join()
    return [rows[t] for t in range(len(order))]


def _failed_row(task: tuple[str, int, Query], why: str) -> dict[str, Any]:
    name, i, q = task
    return {
        "planner": name, "map": q.map_name, "query": i, "start": q.start, "goal": q.goal,
        "success": False, "first_solution_s": None, "cost_1s": None, "cost_10s": None,
        "motions_checked": 0, "motions_to_first_solution": None, "wall_s": None,
        "error": why,
    }
