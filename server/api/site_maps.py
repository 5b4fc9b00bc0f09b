"""The server's sites and their maps: ids, generation, the map cache, goal validation.

Maps are built on first use through the mapping part's cached
``server.sim.site_map.load_or_build_site_map`` (the same cache the mission and planning
workers read) and kept in memory; a per-site lock makes concurrent requests wait for one
build instead of starting several.
Frames: the world frame G, z up; a site spans x, y in [0, size_m] (m).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

from server.api.errors import Unavailable, redact_paths
from server.api.goal_list import Goal
from server.api.settings import Settings
from server.autonomy.errors import InvalidInput, OutsideMap
from server.autonomy.rover_spec import DEFAULT_SPEC

SITE_NAMES: dict[int, str] = {1: "benign", 2: "rough", 3: "ridges"}
ELEVATION_CACHE_KEEP = 8  # elevation grids kept per map (one per resolution asked)


@dataclass
class SiteEntry:
    """One site's cached state: its generated Site and its map."""

    site: Any = None
    terrain_map: Any = None
    settler: Any = None
    state: str = "absent"  # absent | building | ready | failed
    detail: str = ""
    elevations: dict[float, Any] = field(default_factory=dict)


class SiteMaps:
    """Sites 1-3 of the server (generated from ``settings.seed`` at ``settings.site_size_m``).

    Args:
        settings: Server settings (seed, site_size_m).
    """

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self._entries = {sid: SiteEntry() for sid in SITE_NAMES}
        self._locks = {sid: threading.Lock() for sid in SITE_NAMES}
        self._state_lock = threading.Lock()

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

    def site(self, site_id: int) -> Any:
        """The generated Site (mesh, fragile patches, suggested mission); cached."""
        self.check_site_id(site_id)
        with self._locks[site_id]:
            e = self._entries[site_id]
            if e.site is None:
                from server.sim.sites import generate_site  # open3d, trimesh: on first use

                e.site = generate_site(site_id, seed=self.settings.seed,
                                       size_m=self.settings.site_size_m)
            return e.site

    def suggested_start(self, site_id: int) -> tuple[float, float, float]:
        """The site's suggested start (x m, y m, yaw rad)."""
        mission = self.site(site_id).mission
        if mission is None:
            raise InvalidInput(f"site {site_id} has no suggested start; give a start pose")
        x, y, yaw = mission.start
        return float(x), float(y), float(yaw)

    # ---- maps -----------------------------------------------------------------------------
    def terrain_map(self, site_id: int) -> Any:
        """The site's TerrainMap, built (or loaded from the cache) on first use (blocking)."""
        self.check_site_id(site_id)
        with self._locks[site_id]:
            e = self._entries[site_id]
            if e.terrain_map is not None:
                return e.terrain_map
            with self._state_lock:
                e.state, e.detail = "building", ""
            try:
                # the map builder (open3d, trimesh) loads on the first map, not with the app
                from server.sim.site_map import load_or_build_site_map

                tmap = load_or_build_site_map(site_id, self.settings.seed,
                                              self.settings.site_size_m)
            except Exception as exc:
                with self._state_lock:
                    e.state, e.detail = "failed", redact_paths(f"{type(exc).__name__}: {exc}")
                raise
            with self._state_lock:
                e.terrain_map, e.state, e.detail = tmap, "ready", ""
            return tmap

    def loaded_map(self, site_id: int) -> Any | None:
        """The site's map if it is already in memory, else None (never builds)."""
        self.check_site_id(site_id)
        with self._state_lock:
            return self._entries[site_id].terrain_map

    def elevation(self, site_id: int, resolution_m: float) -> Any:
        """The loaded map's elevation grid at ``resolution_m``, computed once per map.

        Raises:
            Unavailable: the map is not in memory (reads never build: POST the map first).
        """
        tmap = self.loaded_map(site_id)
        if tmap is None:
            state, _ = self.state(site_id)
            raise Unavailable(f"the map of site {site_id} is {state}, not built; build it with "
                              f"POST /api/v1/sites/{site_id}/map (token) and retry")
        with self._locks[site_id]:
            cache = self._entries[site_id].elevations
            if resolution_m not in cache:
                if len(cache) >= ELEVATION_CACHE_KEEP:
                    cache.pop(next(iter(cache)))
                cache[resolution_m] = tmap.elevation(max(resolution_m, tmap.resolution_m))
            return cache[resolution_m]

    # ---- validation -----------------------------------------------------------------------
    def check_goals(self, site_id: int, goals: list[Goal], what: str = "goal",
                    modes: int = 2, single_mode: str = "active") -> None:
        """Raise a 422-class error if a goal is off the site, off the map or cannot settle.

        The settle check is the planner's own (``settle_endpoint``), so a goal accepted here
        is one the planner accepts; its message gives the reason and the nearest settleable
        pose within 1 m.

        Raises:
            OutsideMap: a goal lies outside [0, size_m]^2 or the map's bounds.
            GoalNotTraversable: the rover cannot settle at the goal (reason given).
        """
        size = self.settings.site_size_m
        for i, g in enumerate(goals):
            if not (0.0 <= g.x <= size and 0.0 <= g.y <= size):
                raise OutsideMap(f"{what} {i} at ({g.x:.2f}, {g.y:.2f}) m is off site {site_id},"
                                 f" which spans x, y in [0, {size:g}] m; pick a point inside it")
        # ompl and numba (the planner's endpoint checks) load on the first goal check
        from server.autonomy.planner.endpoints import settle_endpoint
        from server.autonomy.planner.sampler import StateValidity

        validity = StateValidity(self.settler(site_id), modes, single_mode=single_mode)
        for i, g in enumerate(goals):
            settle_endpoint(validity, f"{what} {i}", g.x, g.y, g.yaw_rad,
                            0.0 if g.yaw_rad is None else g.yaw_rad)

    def settler(self, site_id: int) -> Any:
        """The site's Settler (built once per map; settling is re-entrant)."""
        tmap = self.terrain_map(site_id)
        with self._locks[site_id]:
            e = self._entries[site_id]
            if e.settler is None:
                from server.autonomy.settle import Settler  # numba: on the first settle

                e.settler = Settler(tmap, DEFAULT_SPEC)
            return e.settler


