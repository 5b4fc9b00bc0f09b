"""The Navigator's planning step: one leg's plan, and when to make the next one.

:func:`plan_leg` plans from the rover's estimate to the current goal (local-only: to a
sub-goal) on the map it is given (:func:`planning_map`), with the keep-outs shrunk clear of
the rover, and keeps only a path the Navigator can drive. :class:`ReplanWatch` holds what
decides the next re-plan: the plan-failure budget, the distance driven on the plan and the
closest approach to it (the off-path trigger). Frames: poses and goals in G (m, rad).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from server.autonomy.errors import EuropaNavError
from server.autonomy.local_goal import local_subgoals
from server.autonomy.navigator_types import NavigatorParams, PlanFn
from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut, clear_of_rover
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.stance_ground import fill_stance_ground
from server.autonomy.transforms import Pose


@dataclass
class ReplanWatch:
    """What decides the next replan: the plan-failure budget and the replan triggers."""

    failures: int = 0  # consecutive failed plans
    retry_t_s: float = -math.inf  # no plan before this (s)
    dist_since_plan_m: float = 0.0  # odometry driven on the current plan (m)
    path_approach_m: float = math.inf  # closest R has come to the current path (m)

    def off_path(self, path_xy: np.ndarray, pose: Pose, allowance_m: float) -> bool:
        """R is ``allowance_m`` farther from the path (``path_xy``, (N, 2) in G) than it has
        come to it since it was planned.

        A plan may start away from R (at the nearest settleable pose when R's own pose does
        not settle on the map, e.g. inside the LiDAR's blind disk on a local-only map); the
        tracker drives there first. So the allowance is measured from the closest approach
        to the path, not from the path itself.
        """
        d = float(np.min(np.linalg.norm(path_xy - [pose.x, pose.y], axis=1)))
        self.path_approach_m = min(self.path_approach_m, d)
        return d > self.path_approach_m + allowance_m


def planning_map(params: NavigatorParams, global_map: Any, localizer: Any, pose: Pose,
                 spec: RoverSpec) -> Any:
    """The global map, or the local map with the stance ground in the LiDAR's blind disk
    (None while the localizer has no local map yet)."""
    if params.map_kind == "global":
        return global_map
    local = localizer.local_map()
    return None if local is None else fill_stance_ground(local, pose, spec)


@dataclass(frozen=True)
class LegPlan:
    """The outcome of :func:`plan_leg`.

    Attributes:
        path: The path to drive, or None.
        message: Why there is none ("" with a path).
        plan_wall_s: Planning time of every path the plan function returned (s).
    """

    path: PlannedPath | None
    message: str
    plan_wall_s: float


def plan_leg(plan_fn: PlanFn, tmap: Any, pose: Pose, goal: tuple[float, float],
             keep_outs: Sequence[KeepOut], params: NavigatorParams,
             spec: RoverSpec) -> LegPlan:
    """Plan from ``pose`` to ``goal`` (local-only: to the first reachable sub-goal).

    Keep-outs are kept at full size by the Navigator; each plan sees them shrunk (or
    dropped) to stay off the rover where it stands (a pillar under the wheels: no
    settleable start). A path is kept when it is exact, or, on a local-only map, when it is
    approximate but ends ``goal_tolerance_m`` away from the start.
    """
    start = (pose.x, pose.y, pose.yaw)
    if params.map_kind == "local":
        targets = local_subgoals(tmap, start, goal, params.local_goal)
    else:
        targets = [goal]
    last_err = "no reachable sub-goal on the local map"
    rp = params.recovery
    cleared = (clear_of_rover(spec, k, pose, rp.clear_margin_m, rp.min_keep_out_radius_m)
               for k in keep_outs)
    shrunk = tuple(k for k in cleared if k is not None)
    wall_s = 0.0
    for target in targets:
        try:
            path = plan_fn(tmap, start, target, shrunk)
        except EuropaNavError as exc:
            last_err = f"{type(exc).__name__}: {exc}"
            continue
        wall_s += float(path.plan_time_s)
        if path.poses and path.status == "approximate" and params.map_kind == "local":
            end = path.poses[-1].pose
            if math.hypot(end.x - start[0], end.y - start[1]) < params.goal_tolerance_m:
                last_err = f"partial path to {target} makes no progress"
                continue
            return LegPlan(path, "", wall_s)
        if path.poses and path.status == "exact":
            return LegPlan(path, "", wall_s)
        last_err = f"planner returned status {path.status!r} to {target}" + (
            f": {path.reason}" if path.reason else "")
    return LegPlan(None, last_err, wall_s)
