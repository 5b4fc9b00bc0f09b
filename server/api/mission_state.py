"""The mission manager's value types: engine-side mission options, the terrain a client draws
and picks on, a reader's snapshot of the shared state, and a queued mission.

Re-exported by :mod:`server.api.mission_manager`, which owns the state these describe.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from server.api.goal_list import Goal
from server.autonomy.path import PlannedPath
from server.mission.config import MissionConfig
from server.mission.messages import PlanEvent, Telemetry
from server.mission.plan_options import PlanOptions


@dataclass(frozen=True)
class MissionOptionsSpec:
    """Engine-side mission options (the API's MissionOptions without pydantic).

    Defaults are the mission model's own (:class:`MissionConfig`, :class:`PlanOptions`), so
    they live in one place.
    """

    modes: int = MissionConfig.modes
    single_mode: str = MissionConfig.single_mode
    map_kind: str = MissionConfig.map_kind
    localizer: str = MissionConfig.localizer
    recovery: bool = MissionConfig.recovery
    planner: str = MissionConfig.planner
    plan_time_s: float = MissionConfig.plan_time_s
    plan_budget: str = MissionConfig.plan_budget
    stop_at_first: bool = MissionConfig.plan_stop_at_first
    max_sim_s: float = MissionConfig.max_sim_s
    seed: int | None = None
    mode_cost: str = MissionConfig.mode_cost

    def plan_options(self) -> PlanOptions:
        return PlanOptions(planner=self.planner, plan_time_s=self.plan_time_s,
                           plan_budget=self.plan_budget, modes=self.modes,
                           single_mode=self.single_mode, stop_at_first=self.stop_at_first,
                           mode_cost=self.mode_cost)


@dataclass(frozen=True)
class TerrainView:
    """What a client draws and picks goals on: the top surface of the map the rover plans
    on (not the simulator's truth), and the rover's start.

    Attributes:
        vertices: (N, 3) map-surface mesh vertices in G (m); triangles: (M, 3) indices.
        size_m: Side of the square site (m).
        start: (x m, y m, yaw rad) where a mission's rover starts.
    """

    vertices: Any
    triangles: Any
    size_m: float
    start: tuple[float, float, float]


@dataclass
class Snapshot:
    """A consistent copy of the manager's state for readers (console, websocket, REST).

    Attributes:
        goals, goals_version: The shared goal list and its change counter.
        plan: The current planned path, or None.
        plan_version: Bumped on every new plan (operator plan or a mission's re-plan).
        plan_id: The stored id of the current plan when it is the operator's (what the
            console's Execute runs), else None (a mission's own plan, or none).
        plan_events: The running (or last) mission's plans so far, each with its reason,
            newest last.
        running_id: Id of the running mission, or None.
        queued_ids: Missions waiting, in order.
        telemetry: Latest telemetry of the running (or last) mission, or None.
        telemetry_seq: Bumped on every telemetry message.
        track: Executed (x, y, z) of the running (or last) mission, in G (m).
        last_mission_id: The most recent mission this server ran.
    """

    goals: list[Goal]
    goals_version: int
    plan: PlannedPath | None
    plan_version: int
    running_id: int | None
    queued_ids: list[int]
    telemetry: Telemetry | None
    telemetry_seq: int
    track: list[tuple[float, float, float]] = field(default_factory=list)
    last_mission_id: int | None = None
    plan_id: int | None = None
    plan_events: list[PlanEvent] = field(default_factory=list)


@dataclass(frozen=True)
class QueuedMission:
    """A mission waiting for the rover: its id, config and the approved plan it drives."""

    mission_id: int
    config: MissionConfig
    approved: PlannedPath | None = None

    def child_config(self) -> dict[str, Any]:
        """The mission process's argument (``mission_child``): the config's fields, plus
        the approved plan's ``to_dict()`` when there is one."""
        out = self.config.to_dict()
        if self.approved is not None:
            out["approved_plan"] = self.approved.to_dict()
        return out
