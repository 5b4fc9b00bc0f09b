"""The plan-function policy of a mission: which planner, what budget, where a plan starts.

:func:`make_plan_fn` gives the Navigator its ``plan_fn(map, start, goal, keep_outs)``: the
OMPL Planner on the map, with keep-out pillars as a local patch, the mission's budget (motion checks or
wall-clock seconds, ``MissionConfig.plan_budget``) and the start fallback. Frames: start
(x m, y m, yaw rad) and goal (x m, y m) in G.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from server.autonomy.errors import GoalNotTraversable
from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import RoverSpec
from server.mission.config import MissionConfig
from server.mission.mode_costs import mode_costs_for
from server.mission.plan_options import planner_budget

LOCAL_PLAN_TIME_S = 1.5
"""Planner budget per sub-goal on a local-only map (s); ABIT* finds 15-25 m global-map
paths in a median 0.1 s, and local sub-goals lie within 6 m."""


def make_plan_fn(spec: RoverSpec, cfg: MissionConfig) -> Callable[..., PlannedPath]:
    """The Navigator's plan function: the OMPL Planner on the map plus keep-out pillars.

    A Planner (its settle lookup, stand layer and lattice graphs) is reused while the map
    object is the same; keep-outs patch it locally at each plan.
    When the rover's own pose does not settle on the map (e.g. a wheel over a patch the
    survey missed, or a local map whose blind disk the stance ground did not cover), the
    plan starts from the nearest settleable pose within 1 m (3 m on a local-only map)
    instead (the tracker drives there first); a goal that does not settle still fails.
    """
    # The planner loads ompl: only a process that plans pays for it.
    from server.autonomy.planner import Planner
    from server.autonomy.planner.endpoints import nearest_settleable
    from server.autonomy.planner.map_layers import hold_map_graph
    from server.autonomy.planner.sampler import StateValidity

    cache: dict[str, Any] = {"key": None, "planner": None, "n": 0}
    mode_costs = mode_costs_for(cfg.mode_cost)  # the learned model, read once per mission

    def plan(tmap: Any, start: tuple[float, float, float], goal: tuple[float, float],
             keep_outs: Sequence[KeepOut]) -> PlannedPath:
        # One Planner per map: keep-outs are a local patch of its grids and layers
        # (``Planner.plan(keep_outs=...)``), not a map copy and a new Planner per plan.
        if cache["key"] != id(tmap):
            # The old map's grids go before the new ones are built, and so do the start
            # fallback's entries (a cached start error's traceback holds frames, with their
            # planner and map).
            for k in ("near_key", "near", "start_error"):
                cache.pop(k, None)
            cache["planner"] = None
            cache["planner"] = Planner(tmap, spec)
            cache["key"] = id(tmap)
            if cfg.map_kind == "global":  # the map's stored lattice graph (none is built here)
                hold_map_graph(cache["planner"], cfg.modes, cfg.single_mode, mode_costs, build=False)
        keep_outs = tuple(keep_outs)
        key = (id(tmap), keep_outs)
        cache["n"] += 1
        planner = cache["planner"]

        # A local-only sub-goal lies within a few metres and may be unreachable on the
        # partial map; allow_partial then spends the whole budget (no exact solution ends
        # it early), for each of up to four candidates, at every replan. Cap it.
        budget_s = cfg.plan_time_s if cfg.map_kind == "global" else \
            min(cfg.plan_time_s, LOCAL_PLAN_TIME_S)
        # A budget in motion checks: the same seed plans the same paths on a loaded machine
        # (a first plan past a 5 s wall-clock budget used to go to the lattice fallback).
        time_s, max_motions = planner_budget(budget_s, cfg.plan_budget)

        def run(s: tuple[float, float, float]) -> PlannedPath:
            return planner.plan(
                s, [goal], planner=cfg.planner, time_s=time_s, modes=cfg.modes,
                single_mode=cfg.single_mode,
                stop_at_first=cfg.plan_stop_at_first, seed=cfg.seed * 1000 + cache["n"],
                allow_partial=cfg.map_kind == "local", lattice_fallback=cfg.map_kind == "global",
                max_motions=max_motions, keep_outs=keep_outs, mode_costs=mode_costs)

        near_key = (key, tuple(start))
        if cache.get("near_key") == near_key:  # same start on the same map: known to fail
            near = cache["near"]
            if near is None:
                raise cache["start_error"]
            return run(near)
        try:
            return run(start)
        except GoalNotTraversable as exc:
            if not str(exc).startswith("start"):
                raise
            # Local-only maps are sparse near the rover, so search farther than on the survey
            # map. The navigator tries several sub-goals from one start: search once per start.
            radius = 3.0 if cfg.map_kind == "local" else 1.0
            near = nearest_settleable(StateValidity(planner.settler_for(keep_outs), cfg.modes,
                                                    single_mode=cfg.single_mode), start[0],
                                      start[1], search_radius_m=radius)
            cache.update(near_key=near_key, near=near, start_error=exc)
            if near is None:
                raise
            return run(near)

    return plan
