"""The shared goal list (what the console shows) and Plan / Execute through it."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body
from fastapi.concurrency import run_in_threadpool

from server.api.deps import AuthDep, ManagerDep
from server.api.goal_list import Goal
from server.api.mission_manager import MissionManager
from server.api.mission_state import MissionOptionsSpec
from server.api.routers.missions import mission_model
from server.api.schemas import (
    ErrorModel,
    ExecuteOptions,
    GoalListModel,
    GoalModel,
    GoalOrder,
    MissionModel,
    PlannedPathModel,
    PlanOptionsModel,
    SharedStateModel,
)
from server.api.store import wire

router = APIRouter(prefix="/goals", tags=["goals"])
_ERRORS: dict[int | str, dict[str, Any]] = {422: {"model": ErrorModel}, 401: {"model": ErrorModel}}


def _goal_list(manager: MissionManager) -> GoalListModel:
    goals, version = manager.goals.snapshot()
    return GoalListModel(goals=[GoalModel(x=g.x, y=g.y, yaw_rad=g.yaw_rad) for g in goals],
                         version=version)


@router.get("", response_model=GoalListModel)
def list_goals(manager: ManagerDep) -> GoalListModel:
    return _goal_list(manager)


@router.post("", response_model=GoalListModel, dependencies=[AuthDep], responses=_ERRORS)
async def add_goal(goal: GoalModel, manager: ManagerDep) -> GoalListModel:
    """Append a goal (checked: on the map and the rover can settle there)."""
    await run_in_threadpool(manager.add_goal, goal.x, goal.y, goal.yaw_rad)
    return _goal_list(manager)


@router.put("", response_model=GoalListModel, dependencies=[AuthDep], responses=_ERRORS)
async def replace_goals(goals: list[GoalModel], manager: ManagerDep) -> GoalListModel:
    await run_in_threadpool(manager.replace_goals, [Goal(g.x, g.y, g.yaw_rad) for g in goals])
    return _goal_list(manager)


@router.delete("", response_model=GoalListModel, dependencies=[AuthDep], responses=_ERRORS)
def clear_goals(manager: ManagerDep) -> GoalListModel:
    manager.clear_goals()
    return _goal_list(manager)


@router.delete("/{index}", response_model=GoalListModel, dependencies=[AuthDep],
               responses=_ERRORS)
def remove_goal(index: int, manager: ManagerDep) -> GoalListModel:
    manager.remove_goal(index)
    return _goal_list(manager)


@router.post("/reorder", response_model=GoalListModel, dependencies=[AuthDep],
             responses=_ERRORS)
def reorder_goals(body: GoalOrder, manager: ManagerDep) -> GoalListModel:
    manager.reorder_goals(list(body.order))
    return _goal_list(manager)


@router.post("/plan", response_model=PlannedPathModel, dependencies=[AuthDep],
             responses=_ERRORS)
async def plan_goals(manager: ManagerDep,
                     body: Annotated[PlanOptionsModel | None, Body()] = None) -> PlannedPathModel:
    """Plan from the site's start through the shared goal list (the console's Plan); the
    answer's id is what Execute's ``plan_id`` approves."""
    o = body or PlanOptionsModel()
    plan_id, path = await run_in_threadpool(manager.plan_goal_list, o.plan_options())
    return PlannedPathModel.model_validate({**wire(path), "id": plan_id})


@router.post("/execute", response_model=MissionModel, status_code=201,
             dependencies=[AuthDep], responses={**_ERRORS, 409: {"model": ErrorModel},
                                                404: {"model": ErrorModel}})
async def execute_goals(manager: ManagerDep,
                        body: Annotated[ExecuteOptions | None, Body()] = None) -> MissionModel:
    """Run a mission through the shared goal list (the console's Execute); with ``plan_id``
    it drives that approved plan (409 "plan again" if the goals or options changed)."""
    o = body or ExecuteOptions()
    spec = MissionOptionsSpec(**o.model_dump(exclude={"plan_id"}))
    mid = await run_in_threadpool(manager.execute_goal_list, spec, o.plan_id)
    return mission_model(manager.mission(mid))


@router.get("/state", response_model=SharedStateModel)
def shared_state(manager: ManagerDep) -> SharedStateModel:
    """The manager's snapshot: goals, current plan, running/queued missions, telemetry."""
    s = manager.snapshot()
    return SharedStateModel.model_validate({
        "goals": [GoalModel(x=g.x, y=g.y, yaw_rad=g.yaw_rad).model_dump() for g in s.goals],
        "goals_version": s.goals_version, "plan": wire(s.plan),
        "plan_version": s.plan_version, "plan_id": s.plan_id,
        "plan_events": [wire(e) for e in s.plan_events],
        "running_id": s.running_id, "queued_ids": s.queued_ids,
        "telemetry": wire(s.telemetry), "telemetry_seq": s.telemetry_seq,
        "track_points": len(s.track), "last_mission_id": s.last_mission_id})
