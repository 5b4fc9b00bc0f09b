"""Planning in a long-lived worker process, so the event loop keeps answering and a C++
crash inside OMPL or open3d kills only the worker (it is restarted on the next plan).

The worker keeps the maps it loaded (by folder) so repeated plans on one site are fast.
This module is imported by the spawned child: it must stay light (stdlib at import time).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import threading
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from server.api.errors import Unavailable

# Seconds a worker may take beyond the plan's own time budget (map loading, settling).
PLAN_SLACK_S = 120.0


@dataclass(frozen=True)
class PlanJob:
    """One planning request for the worker.

    Attributes:
        site_id, seed, size_m: The site whose cached map to plan on
            (``server.sim.site_map.load_or_build_site_map``).
        start: (x m, y m, yaw rad) in G.
        goals: (x, y) or (x, y, yaw) per goal, in order.
        planner, time_s, modes, stop_at_first, seed, single_mode: ``Planner.plan`` arguments.
    """

    site_id: int
    seed: int
    size_m: float
    start: tuple[float, float, float]
    goals: tuple[tuple[float, ...], ...]
    planner: str
    time_s: float
    modes: int
    stop_at_first: bool
    plan_seed: int
    single_mode: str = "active"


def _worker_main(conn: Connection) -> None:
    """Serve PlanJobs until "stop" or EOF; answer ("ok", path dict) or ("error", exc)."""
    maps: dict[tuple[int, int, float], Any] = {}
    try:
        from server.autonomy.planner import Planner
        from server.autonomy.rover_spec import DEFAULT_SPEC
        from server.sim.site_map import load_or_build_site_map

        while True:
            try:
                job = conn.recv()
            except (EOFError, OSError):
                break
            if job == "stop":
                break
            try:
                key = (job.site_id, job.seed, job.size_m)
                if key not in maps:
                    maps.clear()  # keep one map in memory
                    maps[key] = load_or_build_site_map(job.site_id, job.seed, job.size_m)
                path = Planner(maps[key], DEFAULT_SPEC).plan(
                    start=job.start, goals=list(job.goals), planner=job.planner,
                    time_s=job.time_s, modes=job.modes, stop_at_first=job.stop_at_first,
                    seed=job.plan_seed, single_mode=job.single_mode, lattice_fallback=True,
                )
                conn.send(("ok", path.to_dict()))
            except Exception as exc:
                try:
                    pickle.dumps(exc)
                    conn.send(("error", exc))
                except Exception:
                    conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        conn.close()
        os._exit(0)


class PlanWorker:
    """Parent-side handle of the planning process (started on first use; one plan at a time)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._proc: Any = None
        self._conn: Connection | None = None

    def _ensure(self) -> Connection:
        if self._proc is not None and self._proc.is_alive() and self._conn is not None:
            return self._conn
        self._reset()
        ctx = mp.get_context("spawn")
        parent, child = ctx.Pipe(duplex=True)
        self._proc = ctx.Process(target=_worker_main, args=(child,), name="rover-planner",
                                 daemon=True)
        self._proc.start()
        child.close()
        self._conn = parent
        return parent

    def _reset(self) -> None:
        if self._conn is not None:
            self._conn.close()
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.kill()
            self._proc.join(5.0)
        self._proc, self._conn = None, None

    def plan(self, job: PlanJob) -> dict[str, Any]:
        """Plan in the worker (blocking; call off the event loop). Returns PlannedPath.to_dict().

        Raises:
            EuropaNavError: whatever the planner raised (bad goal, cannot settle, ...).
            Unavailable: the worker crashed or timed out (it is restarted next time).
        """
        with self._lock:
            conn = self._ensure()
            try:
                conn.send(job)
                if not conn.poll(job.time_s + PLAN_SLACK_S):
                    self._reset()
                    raise Unavailable(
                        f"the planner worker gave no answer within {job.time_s + PLAN_SLACK_S:.0f}"
                        " s and was restarted; retry, perhaps with a smaller plan_time_s")
                kind, payload = conn.recv()
            except (EOFError, OSError, BrokenPipeError) as exc:
                code = self._proc.exitcode if self._proc is not None else None
                self._reset()
                raise Unavailable(
                    f"the planner worker died (exit code {code}); it restarts on the next "
                    "request: retry") from exc
        if kind == "ok":
            return dict(payload)
        raise payload

    def close(self) -> None:
        with self._lock:
            if self._conn is not None and self._proc is not None and self._proc.is_alive():
                try:
                    self._conn.send("stop")
                    self._proc.join(5.0)
                except (BrokenPipeError, OSError):
                    pass
            self._reset()
