"""The server's sites and their maps: ids, map state, goal validation, the served terrain.

The engine side (generating a site, building or loading its map, settling goals, elevation)
runs in the site worker process (:mod:`server.api.site_worker`); this class keeps only the
small answers (site info, map grid, elevation grids, the terrain mesh) and each map's state,
and hands the engine's typed errors on unchanged. A per-site lock makes concurrent requests
wait for one build instead of starting several.
Frames: the world frame G, z up; a site spans x, y in [0, size_m] (m).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

from server.api.errors import Unavailable, redact_paths
from server.api.goal_list import Goal
from server.api.settings import Settings
from server.api.site_worker import MapInfo, SiteInfo, SiteKey, SiteRequest, SiteWorker, TerrainMesh
from server.autonomy.errors import InvalidInput, OutsideMap
from server.mission.plan_options import PlanOptions

SITE_NAMES: dict[int, str] = {1: "benign", 2: "rough", 3: "ridges"}
ELEVATION_CACHE_KEEP = 8  # elevation grids kept per map (one per resolution asked)


@dataclass
class SiteEntry:
    """One site's cached answers and its map's state."""

    info: SiteInfo | None = None
    map_info: MapInfo | None = None
    terrain: TerrainMesh | None = None
    state: str = "absent"  # absent | building | ready | failed
    detail: str = ""
    elevations: dict[float, Any] = field(default_factory=dict)


class SiteMaps:
    """Sites 1-3 of the server (generated from ``settings.seed`` at ``settings.site_size_m``).

    Args:
        settings: Server settings (seed, site_size_m).
        worker: The site worker (None: one of its own, started on first use).
    """

    def __init__(self, settings: Settings, worker: SiteWorker | None = None) -> None:
        self.settings = settings
        self.worker = worker or SiteWorker()
        self._entries = {sid: SiteEntry() for sid in SITE_NAMES}
        self._locks = {sid: threading.Lock() for sid in SITE_NAMES}
        self._state_lock = threading.Lock()

    def _key(self, site_id: int) -> SiteKey:
        return SiteKey(site_id, self.settings.seed, self.settings.site_size_m)

    # ---- ids and sites --------------------------------------------------------------------
    def check_site_id(self, site_id: int) -> None:
        if site_id not in SITE_NAMES:
            raise InvalidInput(f"unknown site {site_id}; the sites are "
                               + ", ".join(f"{k} ({v})" for k, v in SITE_NAMES.items()))

    def state(self, site_id: int) -> tuple[str, str]:
        """(map state, detail) of a site: absent, building, ready or failed."""
        self.check_site_id(site_id)
        with self._state_lock:
            e = self._entries[site_id]
            return e.state, e.detail

    def site_info(self, site_id: int) -> SiteInfo:
        """The site's side and suggested mission (generated in the worker once; blocking)."""
        self.check_site_id(site_id)
        with self._locks[site_id]:
            e = self._entries[site_id]
            if e.info is None:
                e.info = self.worker.ask(SiteRequest("site", self._key(site_id)))
            return e.info

    def suggested_start(self, site_id: int) -> tuple[float, float, float]:
        """The site's suggested start (x m, y m, yaw rad)."""
        start = self.site_info(site_id).start
        if start is None:
            raise InvalidInput(f"site {site_id} has no suggested start; give a start pose")
        return start

    # ---- maps -----------------------------------------------------------------------------
    def ensure_map(self, site_id: int) -> MapInfo:
        """Build the site's map in the worker (or load it from the cache) once; its grid."""
        self.check_site_id(site_id)
        with self._locks[site_id]:
            e = self._entries[site_id]
            if e.map_info is not None:
                return e.map_info
            with self._state_lock:
                e.state, e.detail = "building", ""
            try:
                info = self.worker.ask(SiteRequest("map", self._key(site_id)))
            except Exception as exc:
                with self._state_lock:
                    e.state, e.detail = "failed", redact_paths(f"{type(exc).__name__}: {exc}")
                raise
            with self._state_lock:
                e.map_info, e.state, e.detail = info, "ready", ""
            return info

    def map_info(self, site_id: int) -> MapInfo | None:
        """The site's map grid if it is built, else None (never builds)."""
        self.check_site_id(site_id)
        with self._state_lock:
            return self._entries[site_id].map_info

    def elevation(self, site_id: int, resolution_m: float) -> Any:
        """The built map's elevation grid at ``resolution_m``, computed once per resolution.

        Raises:
            Unavailable: the map is not built (reads never build: POST the map first).
        """
        if self.map_info(site_id) is None:
            state, _ = self.state(site_id)
            raise Unavailable(f"the map of site {site_id} is {state}, not built; build it with "
                              f"POST /api/v1/sites/{site_id}/map (token) and retry")
        with self._locks[site_id]:
            cache = self._entries[site_id].elevations
            if resolution_m not in cache:
                if len(cache) >= ELEVATION_CACHE_KEEP:
                    cache.pop(next(iter(cache)))
                cache[resolution_m] = self.worker.ask(SiteRequest(
                    "elevation", self._key(site_id), resolution_m=resolution_m))
            return cache[resolution_m]

    def terrain(self, site_id: int) -> TerrainMesh:
        """The map's top surface as a mesh (what the console draws and picks goals on);
        builds the map first if needed."""
        self.ensure_map(site_id)
        with self._locks[site_id]:
            e = self._entries[site_id]
            if e.terrain is None:
                e.terrain = self.worker.ask(SiteRequest("terrain", self._key(site_id)))
            return e.terrain

    # ---- validation -----------------------------------------------------------------------
    def check_goals(self, site_id: int, goals: list[Goal], what: str = "goal",
                    modes: int = PlanOptions.modes,
                    single_mode: str = PlanOptions.single_mode,
                    start: tuple[float, float, float] | None = None,
                    keep_outs: tuple[Any, ...] = ()) -> None:
        """Raise a 422-class error if a goal is off the site, off the map or cannot settle.

        The settle check is the planner's own (``settle_endpoint``, in the site worker, with
        the keep-outs as the plan sees them), so a goal accepted here is one the planner
        accepts; its message gives the reason and, given the plan's ``start`` and the default
        mode options, the nearest point reachable from the start on the map's lattice graph
        (``planner.goal_reach``), else the nearest settleable pose within 1 m.

        Raises:
            OutsideMap: a goal lies outside [0, size_m]^2 or the map's bounds.
            GoalNotTraversable: the rover cannot settle at the goal (reason given).
        """
        size = self.settings.site_size_m
        for i, g in enumerate(goals):
            if not (0.0 <= g.x <= size and 0.0 <= g.y <= size):
                raise OutsideMap(f"{what} {i} at ({g.x:.2f}, {g.y:.2f}) m is off site {site_id},"
                                 f" which spans x, y in [0, {size:g}] m; pick a point inside it")
        self.ensure_map(site_id)
        self.worker.ask(SiteRequest("goals", self._key(site_id),
                                    goals=tuple((g.x, g.y, g.yaw_rad) for g in goals),
                                    what=what, modes=modes, single_mode=single_mode,
                                    start=start, keep_outs=tuple(keep_outs)))

    def close(self) -> None:
        """Stop the site worker."""
        self.worker.close()
