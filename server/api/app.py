"""``create_app(settings)``: the FastAPI application (nothing is built at import time).

The app owns one Store, one SiteMaps and one MissionManager, kept on ``app.state``; the
console (started by ``rover serve``) drives the same manager. Routes live under ``/api/v1``;
the static landing page from ``settings.web_dir`` is served at ``/``.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles

from server.api.campaign_jobs import CampaignJobs
from server.api.errors import install_error_handlers
from server.api.mission_manager import MissionManager
from server.api.routers import campaigns, goals, health, missions, plans, sites
from server.api.security import RateLimiter, SecurityMiddleware, WebsocketSlots
from server.api.settings import Settings
from server.api.site_maps import SiteMaps
from server.api.store import Store

log = logging.getLogger(__name__)
API_PREFIX = "/api/v1"

DESCRIPTION = """REST API of the europa-nav rover server: site maps, SE(3) plans with
mobility modes, missions on the simulated wheel-on-limb rover, live telemetry (websocket) and
mission history. Poses are named fields `x, y, z, qw, qx, qy, qz` in the world frame (z up,
metres). When the server has a token (`ROVER_API_TOKEN`, or the one `rover serve` generates
and prints), every mutating call needs `Authorization: Bearer <token>` (or the session cookie
of the login URL `/?token=<token>`), and the telemetry websockets need `?token=<token>`. A POST
needs `Content-Type: application/json` (send `{}` for defaults) or an `X-Rover-Client` header.
Requests must name a loopback host or one of `ROVER_ALLOWED_HOSTS`."""


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the API app for ``settings`` (default: from the environment / ``.env``)."""
    settings = settings or Settings()
    store = Store(settings.db_path)
    if store.interrupted_ids:
        log.warning("marked missions %s as interrupted (the server stopped while they ran)",
                    store.interrupted_ids)
    manager = MissionManager(settings, store, SiteMaps(settings))

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        manager.close()
        store.close()

    app = FastAPI(title="europa-nav rover API", version="1.0.0", description=DESCRIPTION,
                  lifespan=lifespan)
    app.state.settings = settings
    app.state.store = store
    app.state.manager = manager
    app.state.campaigns = CampaignJobs(settings, store)
    app.state.rate_limiter = RateLimiter(settings.rate_limit_per_min)
    app.state.ws_slots = WebsocketSlots(settings.max_ws_clients)
    install_error_handlers(app)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST", "PUT", "DELETE"],
                           allow_headers=["Authorization", "Content-Type", "X-Rover-Client"])
    app.add_middleware(SecurityMiddleware, settings=settings)  # outermost: runs first
    api = APIRouter(prefix=API_PREFIX)
    for module in (health, sites, plans, goals, missions, campaigns):
        api.include_router(module.router)
    api.include_router(missions.live_router)
    app.include_router(api)
    if settings.web_dir.is_dir():
        app.mount("/", StaticFiles(directory=settings.web_dir, html=True), name="web")
    else:
        log.warning("no landing page: %s is not a folder", settings.web_dir)
    return app
