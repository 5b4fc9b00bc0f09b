"""Health: is the server up, is the rover busy, where is the console."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import ManagerDep, SettingsDep
from server.api.schemas import HealthModel

router = APIRouter(tags=["health"])


@router.get("/health", response_model=HealthModel)
def health(settings: SettingsDep, manager: ManagerDep) -> HealthModel:
    snap = manager.snapshot()
    console_url = manager.console_url
    return HealthModel(
        status="ok", version="v1", site=settings.site,
        rover="idle" if snap.running_id is None else "busy", running_mission=snap.running_id,
        queued_missions=len(snap.queued_ids), auth_required=settings.token is not None,
        console_url=console_url,
    )
