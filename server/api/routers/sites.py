"""Sites and their maps: list, build, metadata and a downsampled elevation grid."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Query
from fastapi.concurrency import run_in_threadpool

from server.api.deps import AuthDep, RateLimitDep, SettingsDep, SiteMapsDep
from server.api.errors import redact_paths
from server.api.schemas import (
    ElevationModel,
    ErrorModel,
    GoalModel,
    MapMetadataModel,
    PointModel,
    SiteModel,
    StartModel,
)
from server.api.site_maps import SITE_NAMES, SiteMaps
from server.api.store import json_safe
from server.autonomy.errors import InvalidInput

router = APIRouter(prefix="/sites", tags=["sites"])
MAX_ELEVATION_CELLS = 250_000


def _site_model(site_maps: SiteMaps, site_id: int) -> SiteModel:
    state, detail = site_maps.state(site_id)
    s = site_maps.settings
    return SiteModel(site_id=site_id, name=SITE_NAMES[site_id], size_m=s.site_size_m,
                     seed=s.seed, map_state=state, map_detail=detail)  # type: ignore[arg-type]


def _metadata(site_maps: SiteMaps, site_id: int) -> MapMetadataModel:
    state, detail = site_maps.state(site_id)
    info = site_maps.map_info(site_id)
    if info is None:
        return MapMetadataModel(site_id=site_id, state=state, detail=detail)  # type: ignore[arg-type]
    lo, hi = info.bounds_min, info.bounds_max
    return MapMetadataModel(
        site_id=site_id, state=state, detail=detail,  # type: ignore[arg-type]
        resolution_m=info.resolution_m, shape=list(info.shape),
        bounds_min=PointModel(x=lo[0], y=lo[1], z=lo[2]),
        bounds_max=PointModel(x=hi[0], y=hi[1], z=hi[2]),
        metadata=json_safe(public_metadata(info.metadata)),
    )


def public_metadata(metadata: dict[str, Any]) -> dict[str, Any]:
    """Map build metadata without where the server keeps files (paths become their name)."""
    out: dict[str, Any] = {}
    for k, v in metadata.items():
        if isinstance(v, Path) or (isinstance(v, str) and v.startswith(("/", "~"))):
            v = Path(v).name
        elif isinstance(v, str):
            v = redact_paths(v)
        out[str(k)] = v
    return out


@router.get("", response_model=list[SiteModel])
def list_sites(site_maps: SiteMapsDep) -> list[SiteModel]:
    """Every site this server can map and drive on."""
    return [_site_model(site_maps, sid) for sid in SITE_NAMES]


@router.get("/{site_id}", response_model=SiteModel)
def get_site(site_id: int, site_maps: SiteMapsDep) -> SiteModel:
    site_maps.check_site_id(site_id)
    return _site_model(site_maps, site_id)


@router.get("/{site_id}/mission", response_model=dict[str, Any], dependencies=[RateLimitDep],
            responses={429: {"model": ErrorModel}})
async def suggested_mission(site_id: int, site_maps: SiteMapsDep) -> dict[str, Any]:
    """The site's suggested start and goals (used when a mission gives no goals)."""
    site_maps.check_site_id(site_id)
    info = await run_in_threadpool(site_maps.site_info, site_id)
    if info.start is None:
        return {"start": None, "goals": []}
    x, y, yaw = info.start
    return {"start": StartModel(x=x, y=y, yaw_rad=yaw).model_dump(),
            "goals": [GoalModel(x=gx, y=gy).model_dump() for gx, gy in info.goals]}


@router.get("/{site_id}/map", response_model=MapMetadataModel)
def map_metadata(site_id: int, site_maps: SiteMapsDep) -> MapMetadataModel:
    """The map's state and, once built, its grid, bounds and build metadata (never builds)."""
    site_maps.check_site_id(site_id)
    return _metadata(site_maps, site_id)


@router.post("/{site_id}/map", response_model=MapMetadataModel, dependencies=[AuthDep])
async def build_map(
    site_id: int, site_maps: SiteMapsDep,
) -> MapMetadataModel:
    """Build the site's map (or load it from the cache); returns when it is ready."""
    site_maps.check_site_id(site_id)
    await run_in_threadpool(site_maps.ensure_map, site_id)
    return _metadata(site_maps, site_id)


@router.get("/{site_id}/map/elevation", response_model=ElevationModel,
            dependencies=[RateLimitDep],
            responses={429: {"model": ErrorModel}, 503: {"model": ErrorModel}})
async def elevation(
    site_id: int, site_maps: SiteMapsDep, settings: SettingsDep,
    resolution_m: Annotated[float, Query(allow_inf_nan=False, gt=0.0, le=100.0,
                                         description="grid spacing (m)")] = 0.5,
) -> ElevationModel:
    """Top-surface heights of the built map at ``resolution_m`` (null = unobserved).

    Never builds a map (503 until it is built); each resolution is computed once per map.
    """
    site_maps.check_site_id(site_id)
    cells = (settings.site_size_m / resolution_m + 1) ** 2
    if cells > MAX_ELEVATION_CELLS:
        finest = settings.site_size_m / (math.sqrt(MAX_ELEVATION_CELLS) - 1)
        raise InvalidInput(f"resolution_m {resolution_m} m gives ~{cells:.0f} cells, more than "
                           f"{MAX_ELEVATION_CELLS}; use resolution_m >= {finest:.3f} m")
    elev = await run_in_threadpool(site_maps.elevation, site_id, resolution_m)
    h = np.asarray(elev.heights, dtype=float)
    rows = [[None if not math.isfinite(v) else round(v, 4) for v in row] for row in h.tolist()]
    return ElevationModel(site_id=site_id, x0=elev.x0, y0=elev.y0,
                          resolution_m=elev.resolution_m, nx=h.shape[0], ny=h.shape[1],
                          heights=rows)
