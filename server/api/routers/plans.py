"""Plans: POST a start and goals, get a PlannedPath (SE(3) poses, modes, body-height window)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool

from server.api.deps import AuthDep, ManagerDep, StoreDep
from server.api.errors import NotFound
from server.api.goal_list import Goal
from server.api.schemas import ErrorModel, PlannedPathModel, PlanRequest
from server.api.store import wire
from server.autonomy.recovery import KeepOut

router = APIRouter(prefix="/plans", tags=["plans"])
_ERRORS: dict[int | str, dict[str, Any]] = {422: {"model": ErrorModel, "description": "bad start, goals or options"},
           401: {"model": ErrorModel}, 503: {"model": ErrorModel}}


@router.post("", response_model=PlannedPathModel, dependencies=[AuthDep], responses=_ERRORS)
async def create_plan(req: PlanRequest, manager: ManagerDep) -> PlannedPathModel:
    """Plan from ``start`` through ``goals`` in order, around ``keep_outs``; planning runs in a
    worker process. A goal the rover cannot stand on (unobserved or non-traversable ground, or
    in a keep-out) is a 422 naming the reason and the nearest reachable point."""
    goals = [Goal(g.x, g.y, g.yaw_rad) for g in req.goals]
    start = None if req.start is None else (req.start.x, req.start.y, req.start.yaw_rad)
    keep_outs = tuple(KeepOut(k.x, k.y, k.radius_m, k.z_top_m, k.kind) for k in req.keep_outs)
    plan_id, path = await run_in_threadpool(
        manager.plan, goals, req.site_id, start, req.plan_options(), req.seed, keep_outs)
    return PlannedPathModel.model_validate({**wire(path), "id": plan_id})


@router.get("/{plan_id}", response_model=PlannedPathModel, responses={404: {"model": ErrorModel}})
def get_plan(plan_id: int, store: StoreDep) -> PlannedPathModel:
    row = store.get_plan(plan_id)
    if row is None:
        raise NotFound(f"no plan {plan_id}")
    return PlannedPathModel.model_validate({**row["path"], "id": plan_id})
