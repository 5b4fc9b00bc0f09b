"""Planning in a long-lived worker process, so the event loop keeps answering and a C++
crash inside OMPL or open3d kills only the worker (it is restarted on the next plan).

The worker keeps the last site's map and its Planner, so repeated plans on one site reuse
its settle lookup, stand layer and lattice graphs.
The worker is a :class:`server.childproc.Child`; its errors come back typed. This module is
imported by the web process and by the spawned child: it must stay light at import time.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from server.api.errors import Unavailable
from server.autonomy.errors import EuropaNavError
from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.childproc import Channel, Child, ChildCrashed, ChildTimeout, describe_exit, serve
from server.mission.messages import PlanProgress
from server.mission.mode_costs import mode_costs_for
from server.mission.plan_options import PlanOptions

# Seconds a worker may take beyond the plan's own time budget (map loading, settling).
PLAN_SLACK_S = 120.0
# Seconds the worker may take to end once told to stop, before it is killed.
STOP_GRACE_S = 5.0


@dataclass(frozen=True)
class PlanJob:
    """One planning request for the worker.

    Attributes:
        site_id, seed, size_m: The site whose cached map to plan on
            (``server.sim.site_map.load_or_build_site_map``).
        start: (x m, y m, yaw rad) in G.
        goals: (x, y) or (x, y, yaw) per goal, in order.
        options: How to plan (planner, budget, modes); the budget means what it means in a
            mission (``PlanOptions.budget``).
        plan_seed: The planner's seed.
        keep_outs: Keep-out pillars the plan avoids (``Planner.plan(keep_outs=...)``).
    """

    site_id: int
    seed: int
    size_m: float
    start: tuple[float, float, float]
    goals: tuple[tuple[float, ...], ...]
    options: PlanOptions
    plan_seed: int
    keep_outs: tuple[KeepOut, ...] = ()

    @property
    def time_s(self) -> float:
        """The plan's wall-clock limit per leg (s)."""
        return self.options.budget()[0]


def _serve_plans(channel: Channel) -> None:
    """Worker body: answer each PlanJob with ``PlannedPath.to_dict()`` until told to stop."""
    # ompl, open3d and the simulator's map builder load in the worker only, never in the
    # web process (which imports this module): heavy optional dependencies.
    from server.autonomy.planner import Planner
    from server.autonomy.planner.map_layers import hold_map_graph
    from server.sim.site_map import load_or_build_site_map

    # One map and its Planner (settle lookup, stand layer, lattice graphs) kept: a later
    # plan on the site reuses what the first one built.
    planners: dict[tuple[int, int, float], Any] = {}
    held: set[tuple[Any, ...]] = set()  # (map, mode options) whose stored lattice graph a Planner holds

    def plan(job: PlanJob) -> dict[str, Any]:
        key = (job.site_id, job.seed, job.size_m)
        if key not in planners:
            planners.clear()  # keep one map in memory
            held.clear()
            planners[key] = Planner(load_or_build_site_map(job.site_id, job.seed, job.size_m), DEFAULT_SPEC)
        o = job.options
        if (key, o.modes, o.single_mode, o.mode_cost) not in held:
            # The map's lattice graph for these options: stored with the map (the site worker
            # built the default options' one when it loaded the map), read once per Planner.
            hold_map_graph(planners[key], o.modes, o.single_mode, mode_costs_for(o.mode_cost))
            held.add((key, o.modes, o.single_mode, o.mode_cost))
        time_s, max_motions = o.budget()
        planner = planners[key]
        t0 = time.perf_counter()
        planner.on_progress = lambda leg, cost: channel.emit(
            PlanProgress(leg=leg, cost=cost, t_s=time.perf_counter() - t0).to_dict())
        path = planner.plan(
            start=job.start, goals=list(job.goals), planner=o.planner, time_s=time_s,
            modes=o.modes, stop_at_first=o.stop_at_first, seed=job.plan_seed,
            single_mode=o.single_mode, lattice_fallback=True, max_motions=max_motions,
            mode_costs=mode_costs_for(o.mode_cost), keep_outs=job.keep_outs,
        )
        return path.to_dict()

    serve(channel, plan)


class PlanWorker:
    """Parent-side handle of the planning process (started on first use; one plan at a time)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._child: Child | None = None

    def _ensure(self) -> Child:
        if self._child is not None and self._child.is_alive():
            return self._child
        self._reset()
        self._child = Child(_serve_plans, name="planner worker", reraise=(EuropaNavError,),
                            grace_s=STOP_GRACE_S)
        self._child.start()
        return self._child

    def _reset(self) -> None:
        if self._child is not None:
            self._child.kill()
            self._child.close()
        self._child = None

    def plan(self, job: PlanJob,
             on_progress: Callable[[PlanProgress], None] | None = None) -> PlannedPath:
        """Plan in the worker (blocking; call off the event loop). Returns the path.

        ``on_progress`` gets a :class:`PlanProgress` each time a leg's best cost improves.

        Raises:
            EuropaNavError: whatever the planner raised (bad goal, cannot settle, ...).
            ChildFailed: any other exception of the planner (its traceback is logged).
            Unavailable: the worker crashed or timed out (it is restarted next time).
        """
        limit_s = job.time_s * len(job.goals) + PLAN_SLACK_S
        with self._lock:
            child = self._ensure()
            try:
                path = child.call(job, limit_s, None if on_progress is None else
                                  lambda point: on_progress(PlanProgress.from_dict(point)))
                return PlannedPath.from_dict(path)
            except ChildTimeout as exc:
                self._reset()
                raise Unavailable(
                    f"the planner worker gave no answer within {limit_s:.0f} s and was "
                    "restarted; retry, perhaps with a smaller plan_time_s") from exc
            except ChildCrashed as exc:
                self._reset()
                raise Unavailable(
                    f"the planner worker died ({describe_exit(exc.exitcode)}); it restarts on "
                    "the next request: retry") from exc

    def close(self) -> None:
        """Stop the worker (killed if it does not end within its grace)."""
        with self._lock:
            if self._child is not None and self._child.is_alive():
                self._child.stop()
            self._reset()
