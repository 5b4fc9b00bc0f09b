"""The types the Navigator takes and gives: its protocols, options and per-tick record.

The Navigator (``server.autonomy.navigator``) drives through protocols, never a simulator:
a RoverIO, a LocalizerLike, a MobilityLike, a FailureMonitorLike and a PlanFn.
``NavigatorParams`` are its mission options, ``NavPhase`` what it is doing, ``PlanReason``
why it plans and ``NavTick`` what one control step did.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.local_goal import LocalGoalParams
from server.autonomy.path import Mode, PlannedPath
from server.autonomy.recovery import KeepOut, RecoveryParams
from server.autonomy.rover_io import JointCommand, SensorFrame
from server.autonomy.tracker import TrackerParams, TrackerState
from server.autonomy.transforms import Pose

PlanFn = Callable[[Any, tuple[float, float, float], tuple[float, float], Sequence[KeepOut]],
                  PlannedPath]
"""plan(map, start (x, y, yaw), goal (x, y), keep_outs) -> PlannedPath; may raise
PlanningFailed / GoalNotTraversable / OutsideMap."""

class PlanReason(StrEnum):
    """Why the Navigator made a plan (each plan's mission event names one).

    APPROVED: the operator's approved plan, tracked from the start (no planning).
    START: the first leg of a mission without an approved plan.
    NEXT_GOAL: a goal was reached; the leg to the next one.
    OFF_PATH: R strayed ``off_path_replan_m`` from the tracked path (a large deviation).
    LOCAL_MAP: new map knowledge: the local-only map grew, or a sub-goal was reached.
    RECOVERY: after a failure: backed off, keep-out marked, plan round it.
    THERMAL_HOLD: a thermal hold interrupted the tracking.
    """

    APPROVED = "approved"
    START = "start"
    NEXT_GOAL = "next_goal"
    OFF_PATH = "off_path"
    LOCAL_MAP = "local_map"
    RECOVERY = "recovery"
    THERMAL_HOLD = "thermal_hold"


REPLAN_REASONS = frozenset({PlanReason.OFF_PATH, PlanReason.LOCAL_MAP, PlanReason.RECOVERY,
                            PlanReason.THERMAL_HOLD})
"""The reasons that make a plan a re-plan (the leg already had a path)."""


class NavPhase(StrEnum):
    """What the Navigator is doing; WAIT_MAP to BACKING each have one handler.

    COOL (a thermal hold: every joint held where it is) and DONE (finished: see
    ``Navigator.status``) hold the rover still and have none.
    """

    WAIT_MAP = "wait_map"  # local-only: waiting for the first local map
    PLAN = "plan"  # planning to the current goal (local-only: to a sub-goal)
    TRACK = "track"  # tracking the plan (a tick reports the tracker's state instead)
    STOP = "stop"  # recovery: standing still after a failure
    BACKING = "backing"  # recovery: reversing along the executed track
    COOL = "cool"  # thermal hold
    DONE = "done"


LOCALIZING = "localizing"
"""The tick state while localization is lost (the rover holds still, whatever the phase)."""

TICK_STATES: tuple[str, ...] = (
    *(s.value for s in TrackerState if s is not TrackerState.DONE),
    *(p.value for p in NavPhase if p is not NavPhase.TRACK), LOCALIZING)
"""Every value ``NavTick.phase`` takes: the tracker's steer / drive / reached while tracking
(a finished path leaves TRACK in the same tick), else the phase, or LOCALIZING."""


class LocalizerLike(Protocol):
    def update(self, frame: SensorFrame) -> Any: ...  # LocalizerState

    def local_map(self) -> Any: ...  # TerrainMap | None


class MobilityLike(Protocol):
    def update(self, frame: SensorFrame, vx_mps: float, wz_rad_s: float, mode: Mode,
               body_z_window: tuple[float, float] | None = None, dt: float = ...
               ) -> JointCommand: ...


class FailureMonitorLike(Protocol):
    def update(self, frame: SensorFrame, odom_pose: Pose, commanded_vx_mps: float | None = None,
               commanded_wz_rad_s: float = 0.0, mode: Mode | str | None = None,
               mapped_contact_z: np.ndarray | None = None) -> list[Any]: ...  # FailureEvent


@dataclass(frozen=True)
class NavigatorParams:
    """Mission-level options.

    Attributes:
        map_kind: "global" (plan on the prior map) or "local" (plan on the SLAM local map).
        control_dt_s: Control period (s).
        goal_tolerance_m: The mission's goal tolerance: a goal is reached when the rover
            comes within this xy distance of it (m). Missions judge it on the true pose.
        arrival_radius_m: The navigator counts a goal reached (and stops for the last one)
            when its estimate comes within this xy distance (m). It sits below
            ``goal_tolerance_m`` by a margin for the localization error and the stopping
            distance: with both equal, the rover stopped at the tolerance's edge and whether
            the true pose was inside came down to a centimetre (table1 at 8e11738: 31 of 76
            trials ended 0.35-0.36 m from the goal with 0.01-0.04 m of estimate error).
        replan_every_m: Local-only: replan after driving this far on one plan (m).
        off_path_replan_m: Replan when R is this far (xy) from the planned path (m).
        plan_retry_wait_s: Wait (standing still) after a failed plan before the next (s).
        max_plan_failures: Consecutive failed plans (each a new planner seed) before the
            trial fails; a failure during a recovery is then a failed recovery.
        lost_timeout_s: Localization "lost" for this long ends the trial (s).
        map_wait_s: Local-only: longest wait for the first local map (s).
        tracker: Path tracker tuning.
        recovery: Recovery tuning (recovery.enabled switches it).
        local_goal: Sub-goal selection on the local map.
    """

    map_kind: str = "global"
    control_dt_s: float = 0.05
    goal_tolerance_m: float = 0.35
    arrival_radius_m: float = 0.20
    replan_every_m: float = 2.0
    off_path_replan_m: float = 1.0
    max_plan_failures: int = 3
    plan_retry_wait_s: float = 2.0
    lost_timeout_s: float = 10.0
    map_wait_s: float = 10.0
    tracker: TrackerParams = field(default_factory=TrackerParams)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)
    local_goal: LocalGoalParams = field(default_factory=LocalGoalParams)

    def validate(self) -> None:
        if self.map_kind not in ("global", "local"):
            raise InvalidInput(f"map_kind must be 'global' or 'local', got {self.map_kind!r}")
        for name in ("control_dt_s", "goal_tolerance_m", "arrival_radius_m", "replan_every_m",
                     "off_path_replan_m", "lost_timeout_s", "map_wait_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidInput(f"NavigatorParams.{name} must be finite and > 0, got {v}")
        if self.arrival_radius_m > self.goal_tolerance_m:
            raise InvalidInput(f"NavigatorParams.arrival_radius_m ({self.arrival_radius_m:g} m) "
                               f"must not exceed goal_tolerance_m ({self.goal_tolerance_m:g} m): "
                               "the rover would stop outside the goal tolerance")
        self.tracker.validate()
        self.recovery.validate()


@dataclass
class NavTick:
    """What one step did (the mission runner records and reports it)."""

    t_s: float
    frame: SensorFrame
    estimate: Pose
    health: str
    phase: str  # one of TICK_STATES
    goal_index: int
    waypoint_index: int
    nearest_index: int
    mode: Mode
    vx_mps: float
    wz_rad_s: float
    events: list[Any]
    new_plan: PlannedPath | None
    plan_reason: PlanReason | None = None  # why new_plan was made (None: no new plan)
