"""The field team's intervention, simulated: the paper's semantics for recovery OFF.

The paper's rover had no recovery. At a failure its operators recorded it, freed the rover
and let the trial go on toward its goal (site 2: 8 failures in 9 trials). A mission with
``MissionConfig.operator_interventions`` does the same: when the navigator fails on a
failure the operator can clear (``INTERVENTION_KINDS``: the rover's own failures and a lost
localizer; not "planning", a goal no path reaches, nor "timeout"), the loop

1. records the intervention (time, kind, where);
2. lifts the rover and sets it down on its path past the failure (``set_down_pose``:
   ``SKIP_M`` along the latest plan beyond the plan pose nearest the failure, never closer
   than ``GOAL_CLEAR_M`` to the goal, so an intervention never delivers the rover to its
   goal) through the world's operator hook (``OperatorReset``; the simulator's puts the
   rover down and lets it settle), and re-initialises the localizer at the set-down pose;
3. counts ``OPERATOR_TIME_S`` of mission time for it (against ``max_sim_s``);
4. resumes the navigator (``Navigator.resume``): it plans afresh toward the same goal.

Each failure stays a disengagement; a trial can have several, and completes when the rover
reaches its goals. At most ``MAX_INTERVENTIONS`` per mission. Frames: G; metres, radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from server.autonomy.failure_types import FailureKind
from server.mission.failure_truth import observed_kind

INTERVENTION_KINDS = frozenset({k.value for k in FailureKind} | {"localization_lost"})
"""Failure kinds an operator clears by lifting the rover (not "planning" or "timeout")."""
SKIP_M = 1.0
"""The rover is set down this far (m, along its plan) past the failure."""
GOAL_CLEAR_M = 1.0
"""A set-down pose keeps at least this far (m) from the goal being driven to."""
OPERATOR_TIME_S = 60.0
"""Mission time an intervention costs (s): walking up, lifting, setting down, restarting."""
MAX_INTERVENTIONS = 10
"""Interventions per mission at most; the next failure ends it."""


def interventions_for(recovery: bool) -> bool:
    """Whether a trial or CLI mission simulates the field team's interventions when not told:
    exactly when recovery is off, since recovery OFF is the paper's system (no recovery; its
    operators freed the rover and the trial went on). ``rover mission run`` and the campaigns
    both take their default from here."""
    return not recovery


@runtime_checkable
class OperatorReset(Protocol):
    """A world whose rover an operator can lift and set down (the simulator's can)."""

    def operator_reset(self, x: float, y: float, yaw: float) -> None:
        """Put the rover down at (x, y) in G (m) heading ``yaw`` (rad) and let it settle."""
        ...


@dataclass(frozen=True)
class Intervention:
    """One simulated intervention: when, why, where the rover was and where it was put."""

    t_s: float
    kind: str
    x: float
    y: float
    set_down: tuple[float, float, float]
    time_s: float

    def to_dict(self) -> dict[str, Any]:
        return {"t_s": self.t_s, "kind": self.kind, "x": self.x, "y": self.y,
                "set_down": list(self.set_down), "time_s": self.time_s}


def set_down_pose(path_xyyaw: np.ndarray | Sequence[Sequence[float]], at_xy: tuple[float, float],
                  goal_xy: tuple[float, float], skip_m: float = SKIP_M,
                  goal_clear_m: float = GOAL_CLEAR_M) -> tuple[float, float, float] | None:
    """Where the operator puts the rover: on the path, ``skip_m`` past the failure.

    Args:
        path_xyyaw: (N, 3) poses (x, y, yaw) of the latest plan, in order (G; m, rad).
        at_xy: Where the rover failed (true xy, m).
        goal_xy: The goal it drives to (m).
        skip_m: Arc length (m) past the path pose nearest the failure.
        goal_clear_m: The set-down pose keeps this far (m) from the goal; the pose nearest
            the failure is used when the path has nothing farther that qualifies.

    Returns:
        (x, y, yaw) of a path pose, or None for an empty path.
    """
    path = np.asarray(path_xyyaw, dtype=float).reshape(-1, 3)
    if len(path) == 0:
        return None
    near = int(np.argmin(np.hypot(path[:, 0] - at_xy[0], path[:, 1] - at_xy[1])))
    steps = np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1]))
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    clear = np.hypot(path[:, 0] - goal_xy[0], path[:, 1] - goal_xy[1]) >= goal_clear_m
    ok = np.flatnonzero((arc >= arc[near] + skip_m - 1e-9) & clear)
    ahead = [k for k in ok if k > near]
    k = ahead[0] if ahead else near
    if not ahead:  # nothing clear of the goal ahead: the farthest clear pose up to skip_m
        back = [j for j in range(near, len(path)) if clear[j] and arc[j] <= arc[near] + skip_m]
        k = back[-1] if back else near
    return float(path[k, 0]), float(path[k, 1]), float(path[k, 2])


def straight_set_down(at_xy: tuple[float, float], goal_xy: tuple[float, float],
                      skip_m: float = SKIP_M, goal_clear_m: float = GOAL_CLEAR_M
                      ) -> tuple[float, float, float]:
    """With no plan: ``skip_m`` toward the goal (not closer than ``goal_clear_m``)."""
    dx, dy = goal_xy[0] - at_xy[0], goal_xy[1] - at_xy[1]
    d = math.hypot(dx, dy)
    yaw = math.atan2(dy, dx)
    step = max(0.0, min(skip_m, d - goal_clear_m))
    return (at_xy[0] + step * dx / d if d else at_xy[0],
            at_xy[1] + step * dy / d if d else at_xy[1], yaw)


def can_intervene(kind: str | None, done: int, elapsed_s: float, max_sim_s: float) -> bool:
    """An intervention clears a failure of ``kind`` after ``done`` of them, at mission time
    ``elapsed_s`` of ``max_sim_s`` (s), when the operator's time still fits."""
    return (kind in INTERVENTION_KINDS and done < MAX_INTERVENTIONS
            and elapsed_s + OPERATOR_TIME_S < max_sim_s)


class Operator:
    """Performs the interventions of one mission (see the module docstring).

    Args:
        world: The mission's world; it must implement ``OperatorReset``.
        make_localizer: A localizer re-initialised at a true pose (R in G), or None to
            keep the navigator's (a truth localizer follows the rover by itself).
        max_sim_s: The mission's time limit (s); interventions count against it.
    """

    def __init__(self, world: OperatorReset, make_localizer: Any, max_sim_s: float) -> None:
        self.world = world
        self.make_localizer = make_localizer
        self.max_sim_s = float(max_sim_s)
        self.done: list[Intervention] = []
        self.time_s = 0.0

    def maybe_intervene(self, nav: Any, rec: Any, truth_pose: Any, t_s: float) -> bool:
        """Clear the navigator's failure if an operator can (``can_intervene``): set the
        rover down past it, break the record's track, resume the navigator. Returns whether
        it intervened."""
        if nav.status != "failed" or not can_intervene(nav.failure_class, len(self.done),
                                                       t_s + self.time_s, self.max_sim_s):
            return False
        goal = nav.goals[min(nav.goal_index, len(nav.goals) - 1)]
        at = (float(truth_pose.x), float(truth_pose.y))
        pose = None
        if nav.plans and nav.plans[-1].poses:
            pose = set_down_pose([(pp.pose.x, pp.pose.y, pp.pose.yaw) for pp in nav.plans[-1].poses],
                                 at, goal)
        if pose is None:
            pose = straight_set_down(at, goal)
        # The operator records what the wheel caught on (server.mission.failure_truth).
        kind = observed_kind(str(nav.failure_class), self.world) or str(nav.failure_class)
        self.world.operator_reset(*pose)
        rec.break_track()
        truth = self.world.truth().world_from_rover  # type: ignore[attr-defined]
        nav.resume(None if self.make_localizer is None else self.make_localizer(truth))
        self.done.append(Intervention(float(t_s), kind, at[0], at[1], pose, OPERATOR_TIME_S))
        self.time_s += OPERATOR_TIME_S
        return True

    def summary(self) -> dict[str, Any]:
        """Result keys: ``interventions`` (count), ``intervention_events``, ``intervention_time_s``."""
        return {"interventions": len(self.done),
                "intervention_events": [i.to_dict() for i in self.done],
                "intervention_time_s": self.time_s}
