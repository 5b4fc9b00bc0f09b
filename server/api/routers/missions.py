"""Missions: create (run now or queue), list, get, cancel, events, report, live telemetry."""

from __future__ import annotations

import asyncio
import contextlib
from typing import Annotated, Any

from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect
from fastapi.concurrency import run_in_threadpool

from server.api.deps import AuthDep, ManagerDep, StoreDep
from server.api.errors import NotFound, redact_paths
from server.api.goal_list import Goal
from server.api.mission_manager import MissionManager
from server.api.mission_state import MissionOptionsSpec
from server.api.schemas import (
    ErrorModel,
    MissionCreate,
    MissionEvent,
    MissionModel,
    TrackPointModel,
)
from server.api.security import TOKEN_QUERY, has_credentials
from server.api.store import wire

router = APIRouter(prefix="/missions", tags=["missions"])
TELEMETRY_POLL_S = 0.05


def mission_model(row: dict[str, Any]) -> MissionModel:
    report_url = f"/api/v1/missions/{row['id']}/report" if row.get("has_report") else None
    return MissionModel.model_validate({**row, "report_url": report_url,
                                        "detail": public_detail(str(row.get("detail", "")))})


def public_detail(detail: str) -> str:
    """A stored detail fit to serve: no traceback (older rows had them), no file paths."""
    cut = detail.find("\nTraceback (most recent call last)")
    return redact_paths(detail if cut < 0 else detail[:cut])


@router.post("", response_model=MissionModel, status_code=201, dependencies=[AuthDep],
             responses={409: {"model": ErrorModel, "description": "the rover is busy, or "
                              "the plan_id is not the plan this mission would drive"},
                        404: {"model": ErrorModel, "description": "no such plan_id"},
                        422: {"model": ErrorModel}, 401: {"model": ErrorModel}})
async def create_mission(req: MissionCreate, manager: ManagerDep) -> MissionModel:
    """Start a mission on the rover (409 while another runs, unless ``enqueue``); with
    ``plan_id`` it drives that approved plan (``goals`` null: the plan's goals)."""
    goals = None if req.goals is None else [Goal(g.x, g.y, g.yaw_rad) for g in req.goals]
    spec = MissionOptionsSpec(**req.options.model_dump())
    mid = await run_in_threadpool(manager.submit, goals, spec, req.site_id, req.enqueue,
                                  req.plan_id)
    return mission_model(manager.mission(mid))


@router.get("", response_model=list[MissionModel])
def list_missions(
    store: StoreDep,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> list[MissionModel]:
    """Mission history, newest first, with metrics."""
    return [mission_model(r) for r in store.list_missions(limit, offset)]


@router.get("/{mission_id}", response_model=MissionModel, responses={404: {"model": ErrorModel}})
def get_mission(mission_id: int, manager: ManagerDep) -> MissionModel:
    """A mission's status and metrics, with the latest telemetry while it runs."""
    return mission_model(manager.mission(mission_id))


@router.post("/{mission_id}/cancel", response_model=MissionModel, status_code=202,
             dependencies=[AuthDep],
             responses={404: {"model": ErrorModel}, 409: {"model": ErrorModel},
                        401: {"model": ErrorModel}})
def cancel_mission(mission_id: int, manager: ManagerDep) -> MissionModel:
    """Cancel a queued or running mission (the rover is stopped; status becomes cancelled)."""
    manager.cancel(mission_id)
    return mission_model(manager.mission(mission_id))


@router.get("/{mission_id}/events", response_model=list[MissionEvent],
            responses={404: {"model": ErrorModel}})
def mission_events(mission_id: int, manager: ManagerDep, store: StoreDep) -> list[MissionEvent]:
    manager.mission(mission_id)
    return [MissionEvent.model_validate(e) for e in store.events(mission_id)]


@router.get("/{mission_id}/track", response_model=list[TrackPointModel],
            responses={404: {"model": ErrorModel}})
def mission_track(mission_id: int, manager: ManagerDep, store: StoreDep) -> list[TrackPointModel]:
    """The executed track as recorded while the mission ran (kept even if the server died)."""
    manager.mission(mission_id)
    return [TrackPointModel.model_validate(p) for p in store.track(mission_id)]


@router.get("/{mission_id}/report", response_model=dict[str, Any],
            responses={404: {"model": ErrorModel}})
def mission_report(mission_id: int, manager: ManagerDep, store: StoreDep) -> dict[str, Any]:
    """The full result of a finished mission: metrics, events, every plan and the track."""
    manager.mission(mission_id)
    report = store.report(mission_id)
    if report is None:
        raise NotFound(f"mission {mission_id} has no report yet (it has not finished, or it "
                       "ended without a result); see GET /api/v1/missions/{mission_id}")
    return report


async def stream_telemetry(ws: WebSocket, manager: MissionManager, mission_id: int | None) -> None:
    """Send each new telemetry message of ``mission_id`` (None: whatever runs) until it ends.

    Messages are JSON: ``{"type": "telemetry", "mission_id", "seq", "telemetry"}`` and a last
    ``{"type": "end", "mission_id", "status"}`` once the mission has finished. With a server
    token the URL needs ``?token=<token>`` (or the login cookie); at most
    ``ROVER_MAX_WS_CLIENTS`` are open at once; a client that goes away is dropped at once.
    """
    settings = ws.app.state.settings
    token = settings.token
    if token is not None and not has_credentials(
            token, ws.headers.get("authorization"), ws.headers.get("cookie"),
            ws.query_params.get(TOKEN_QUERY)):
        await ws.close(code=1008, reason="this server needs its token: add ?token=<token>")
        return
    slots = ws.app.state.ws_slots
    if not slots.take():
        await ws.close(code=1013, reason=f"{slots.limit} telemetry websockets are open; retry")
        return
    try:
        await ws.accept()
        gone = asyncio.Event()
        watcher = asyncio.create_task(_watch_disconnect(ws, gone))
        try:
            await _pump(ws, manager, mission_id, gone)
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass  # the client went away mid-send
        finally:
            watcher.cancel()
    finally:
        slots.release()


async def _watch_disconnect(ws: WebSocket, gone: asyncio.Event) -> None:
    """Read (and drop) what the client sends, so that a disconnect is seen at once."""
    try:
        while (await ws.receive())["type"] != "websocket.disconnect":
            pass
    except (WebSocketDisconnect, RuntimeError, OSError):
        pass
    finally:
        gone.set()


async def _pump(ws: WebSocket, manager: MissionManager, mission_id: int | None,
                gone: asyncio.Event) -> None:
    last_seq = -1
    while not gone.is_set():
        snap = manager.snapshot(with_track=False)
        current = snap.running_id if mission_id is None else mission_id
        live = snap.last_mission_id == current and current is not None
        if live and snap.telemetry is not None and snap.telemetry_seq != last_seq:
            last_seq = snap.telemetry_seq
            await ws.send_json({"type": "telemetry", "mission_id": current,
                                "seq": last_seq, "telemetry": wire(snap.telemetry)})
        if mission_id is not None and snap.running_id != mission_id \
                and mission_id not in snap.queued_ids:
            row = await run_in_threadpool(manager.store.get_mission, mission_id)
            await ws.send_json({"type": "end", "mission_id": mission_id,
                                "status": None if row is None else row["status"]})
            await ws.close()
            return
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(gone.wait(), TELEMETRY_POLL_S)


@router.websocket("/{mission_id}/telemetry")
async def mission_telemetry(ws: WebSocket, mission_id: int) -> None:
    """Live telemetry of one mission (JSON messages; see ``stream_telemetry``)."""
    await stream_telemetry(ws, ws.app.state.manager, mission_id)


live_router = APIRouter(tags=["missions"])


@live_router.websocket("/telemetry")
async def live_telemetry(ws: WebSocket) -> None:
    """Live telemetry of whichever mission is running (stays open across missions)."""
    await stream_telemetry(ws, ws.app.state.manager, None)
