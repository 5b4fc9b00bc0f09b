"""The shared goal list (what the console shows) and Plan / Execute through it."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel

from server.api.deps import AuthDep, ManagerDep, SettingsDep
from server.api.goal_list import Goal
from server.api.mission_manager import MissionManager, MissionOptionsSpec
from server.api.routers.missions import mission_model
from server.api.schemas import (
    ErrorModel,
    Finite,
    GoalListModel,
    GoalModel,
    GoalOrder,
    MissionModel,
    MissionOptions,
    Modes,
    PlannedPathModel,
    PlannerName,
)
from server.autonomy.errors import InvalidInput

router = APIRouter(prefix="/goals", tags=["goals"])
_ERRORS: dict[int | str, dict[str, Any]] = {422: {"model": ErrorModel}, 401: {"model": ErrorModel}}


class GoalPlanOptions(BaseModel):
    planner: PlannerName = "abitstar"
    plan_time_s: Finite = 2.0
    modes: Modes = 2


def _goal_list(manager: MissionManager) -> GoalListModel:
    goals, version = manager.goals.snapshot()
    return GoalListModel(goals=[GoalModel(x=g.x, y=g.y, yaw_rad=g.yaw_rad) for g in goals],
                         version=version)


@router.get("", response_model=GoalListModel)
def list_goals(manager: ManagerDep) -> GoalListModel:
    return _goal_list(manager)


@router.post("", response_model=GoalListModel, dependencies=[AuthDep], responses=_ERRORS)
async def add_goal(goal: GoalModel, manager: ManagerDep, settings: SettingsDep) -> GoalListModel:
    """Append a goal (checked: on the map and the rover can settle there)."""
    g = Goal(goal.x, goal.y, goal.yaw_rad)
    await run_in_threadpool(manager.site_maps.check_goals, settings.site, [g])
    manager.goals.add(g)
    return _goal_list(manager)


@router.put("", response_model=GoalListModel, dependencies=[AuthDep], responses=_ERRORS)
async def replace_goals(goals: list[GoalModel], manager: ManagerDep,
                        settings: SettingsDep) -> GoalListModel:
    gs = [Goal(g.x, g.y, g.yaw_rad) for g in goals]
    if len(gs) > settings.max_goals:
        raise InvalidInput(f"{len(gs)} goals given; at most {settings.max_goals} are allowed")
    await run_in_threadpool(manager.site_maps.check_goals, settings.site, gs)
    manager.goals.replace(gs)
    return _goal_list(manager)


@router.delete("", response_model=GoalListModel, dependencies=[AuthDep], responses=_ERRORS)
def clear_goals(manager: ManagerDep) -> GoalListModel:
    manager.goals.clear()
    return _goal_list(manager)


@router.delete("/{index}", response_model=GoalListModel, dependencies=[AuthDep],
               responses=_ERRORS)
def remove_goal(index: int, manager: ManagerDep) -> GoalListModel:
    manager.goals.remove(index)
    return _goal_list(manager)


@router.post("/reorder", response_model=GoalListModel, dependencies=[AuthDep],
             responses=_ERRORS)
def reorder_goals(body: GoalOrder, manager: ManagerDep) -> GoalListModel:
    manager.goals.reorder(list(body.order))
    return _goal_list(manager)


@router.post("/plan", response_model=PlannedPathModel, dependencies=[AuthDep],
             responses=_ERRORS)
async def plan_goals(manager: ManagerDep,
                     body: Annotated[GoalPlanOptions | None, Body()] = None) -> PlannedPathModel:
    """Plan from the site's start through the shared goal list (the console's Plan)."""
    o = body or GoalPlanOptions()
    plan_id, path = await run_in_threadpool(manager.plan_goal_list, o.planner, o.plan_time_s,
                                            o.modes)
    return PlannedPathModel.model_validate({**path, "id": plan_id})


@router.post("/execute", response_model=MissionModel, status_code=201,
             dependencies=[AuthDep], responses={**_ERRORS, 409: {"model": ErrorModel}})
async def execute_goals(manager: ManagerDep,
                        body: Annotated[MissionOptions | None, Body()] = None) -> MissionModel:
    """Run a mission through the shared goal list (the console's Execute)."""
    o = body or MissionOptions()
    spec = MissionOptionsSpec(**o.model_dump())
    mid = await run_in_threadpool(manager.execute_goal_list, spec)
    return mission_model(manager.mission(mid))


@router.get("/state", response_model=dict[str, Any])
def shared_state(manager: ManagerDep) -> dict[str, Any]:
    """The manager's snapshot: goals, current plan, running/queued missions, telemetry."""
    s = manager.snapshot()
    return {"goals": [GoalModel(x=g.x, y=g.y, yaw_rad=g.yaw_rad).model_dump() for g in s.goals],
            "goals_version": s.goals_version, "plan": s.plan, "plan_version": s.plan_version,
            "running_id": s.running_id, "queued_ids": s.queued_ids,
            "telemetry": s.telemetry, "telemetry_seq": s.telemetry_seq,
            "track_points": len(s.track), "last_mission_id": s.last_mission_id}
