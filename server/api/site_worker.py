"""The sites' engine side in a long-lived worker process: maps, goal checks, elevation, terrain.

The web process builds no map and no engine object (Settler, StateValidity, the generated
site): it asks this worker, a :class:`server.childproc.Child`, and gets small answers back
(:class:`SiteInfo`, :class:`MapInfo`, an ``Elevation``, a terrain mesh) or the engine's typed
error (``OutsideMap``, ``GoalNotTraversable``, ...) with its message. The worker keeps the maps
it loaded (``server.sim.site_map.load_or_build_site_map``, the cache the mission and planning
processes read) and one Settler per map; when it loads a map it also makes the planner's
layers ready for the default plan options (``planner.map_layers``: the stand layer and the
lattice graph, stored with the map), so no plan request builds them. This module is imported by the web process and by the
spawned child: it stays light at import time.
Frames: the world frame G, z up; a site spans x, y in [0, size_m] (m).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

from server.api.errors import Unavailable
from server.autonomy.errors import EuropaNavError
from server.autonomy.mapping.dem_map import observed_dem_mesh
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.childproc import Channel, Child, ChildCrashed, ChildTimeout, describe_exit, serve
from server.mission.plan_options import PlanOptions

STOP_GRACE_S = 5.0
"""Seconds the worker may take to end once told to stop, before it is killed."""
MAP_BUILD_LIMIT_S = 3600.0
"""Seconds one request may take: the first one of a site may build its map."""
TERRAIN_RESOLUTION_M = 0.1
"""Grid spacing of the terrain mesh the console draws and picks on (m)."""


@dataclass(frozen=True)
class SiteKey:
    """Which map: the site, the server's seed and the site's side (m)."""

    site_id: int
    seed: int
    size_m: float


@dataclass(frozen=True)
class SiteInfo:
    """What a client needs of a site without its map: its side and suggested mission.

    Attributes:
        size_m: Side of the square site (m).
        start: The suggested start (x m, y m, yaw rad) in G, or None.
        goals: The suggested goals (x, y) in G (m), in order.
    """

    size_m: float
    start: tuple[float, float, float] | None
    goals: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class MapInfo:
    """A built map's grid: ``resolution_m``, voxel ``shape``, bounds in G (m), build metadata."""

    resolution_m: float
    shape: tuple[int, int, int]
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    metadata: dict[str, Any]


@dataclass(frozen=True)
class TerrainMesh:
    """The map's top surface as a triangle mesh: (V, 3) vertices in G (m), (T, 3) indices."""

    vertices: Any
    triangles: Any


@dataclass(frozen=True)
class SiteRequest:
    """One request: ``kind`` is "site", "map", "goals", "elevation" or "terrain".

    Attributes:
        key: The map it is about.
        goals: "goals": (x, y, yaw or None) per pose to check.
        what: "goals": what the poses are called in errors ("goal", "start").
        modes, single_mode: "goals": the planner's mode options (``PlanOptions``).
        resolution_m: "elevation": grid spacing (m).
        start: "goals": the plan's start (x, y, yaw); a refused goal's message then names the
            nearest point reachable from it (default mode options only: the stored graph's).
        keep_outs: "goals": keep-out pillars (``recovery.KeepOut``) the plan avoids.
    """

    kind: str
    key: SiteKey
    goals: tuple[tuple[float, float, float | None], ...] = ()
    what: str = "goal"
    modes: int = 2
    single_mode: str = "active"
    resolution_m: float = TERRAIN_RESOLUTION_M
    start: tuple[float, float, float] | None = None
    keep_outs: tuple[Any, ...] = ()


KINDS = ("site", "map", "goals", "elevation", "terrain")


def _serve_sites(channel: Channel) -> None:
    """Worker body: answer each SiteRequest until told to stop."""
    # open3d, trimesh, numba and ompl (the map builder, the site generator and the planner's
    # endpoint checks) load in the worker only, never in the web process: heavy dependencies.
    from server.autonomy.planner.endpoints import settle_endpoint
    from server.autonomy.planner.goal_reach import nearest_reachable
    from server.autonomy.planner.map_layers import prepare_map_layers
    from server.autonomy.planner.motion import MotionChecker
    from server.autonomy.planner.sampler import StateValidity
    from server.autonomy.planner.traversability import patch_for_keep_outs
    from server.autonomy.settle import Settler
    from server.sim.site_map import load_or_build_site_map
    from server.sim.sites import generate_site

    maps: dict[SiteKey, Any] = {}
    settlers: dict[SiteKey, Any] = {}
    graphs: dict[SiteKey, Any] = {}  # the map's lattice graph for the default plan options
    sites: dict[SiteKey, SiteInfo] = {}

    def terrain_map(key: SiteKey) -> Any:
        if key not in maps:
            maps.clear()  # keep one map in memory
            settlers.clear()
            graphs.clear()
            maps[key] = load_or_build_site_map(key.site_id, key.seed, key.size_m)
            settlers[key] = Settler(maps[key], DEFAULT_SPEC)
            # The planner's layers for the default plan options (the stand layer and the
            # lattice graph), stored with the map once: no plan builds them.
            _, graphs[key] = prepare_map_layers(settlers[key], PlanOptions.modes, PlanOptions.single_mode)
        return maps[key]

    def reach(key: SiteKey, req: SiteRequest, settler: Any, validity: Any) -> Any:
        """(x, y) -> the nearest point reachable from the request's start, or None."""
        graph = graphs.get(key)
        default = (req.modes, req.single_mode) == (PlanOptions.modes, PlanOptions.single_mode)
        start = req.start
        if start is None or graph is None or not default:
            return None
        checker = MotionChecker(settler, req.modes, single_mode=req.single_mode)
        held: list[Any] = []

        def nearest(x: float, y: float) -> Any:
            if not held:
                held.append(patch_for_keep_outs(graph, validity, checker) if settler.keep_outs else graph)
            return nearest_reachable(held[0], checker, start, x, y)

        return nearest

    def answer(req: SiteRequest) -> Any:
        key = req.key
        if req.kind == "site":
            if key not in sites:
                mission = generate_site(key.site_id, seed=key.seed, size_m=key.size_m).mission
                sites[key] = SiteInfo(
                    float(key.size_m),
                    None if mission is None else tuple(float(v) for v in mission.start),  # type: ignore[arg-type]
                    () if mission is None else tuple((float(x), float(y))
                                                     for x, y in mission.goals))
            return sites[key]
        tmap = terrain_map(key)
        if req.kind == "map":
            lo, hi = tmap.bounds_min, tmap.bounds_max
            return MapInfo(float(tmap.resolution_m), tuple(int(n) for n in tmap.shape),  # type: ignore[arg-type]
                           tuple(float(v) for v in lo), tuple(float(v) for v in hi),  # type: ignore[arg-type]
                           dict(tmap.metadata))
        if req.kind == "elevation":
            return tmap.elevation(max(req.resolution_m, tmap.resolution_m))
        if req.kind == "terrain":
            e = tmap.elevation(max(TERRAIN_RESOLUTION_M, tmap.resolution_m))
            return TerrainMesh(*observed_dem_mesh(e.heights, e.resolution_m, (e.x0, e.y0)))
        settler = settlers[key].with_keep_outs(req.keep_outs) if req.keep_outs else settlers[key]
        validity = StateValidity(settler, req.modes, single_mode=req.single_mode)
        near = reach(key, req, settler, validity)
        for i, (x, y, yaw) in enumerate(req.goals):
            settle_endpoint(validity, f"{req.what} {i}", x, y, yaw, 0.0 if yaw is None else yaw,
                            reach=near)
        return None

    serve(channel, answer)


class SiteWorker:
    """Parent-side handle of the site process (started on first use; one request at a time).

    Thread-safe: callers wait for each other (the first request of a site may build its map).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._child: Child | None = None
        self._closed = False

    def ask(self, req: SiteRequest, limit_s: float = MAP_BUILD_LIMIT_S) -> Any:
        """The worker's answer to ``req`` (blocking; call off the event loop).

        Raises:
            EuropaNavError: the engine's typed error (off the map, cannot settle, ...).
            ChildFailed: any other exception of the worker (its traceback is logged).
            Unavailable: the worker crashed or timed out (it is restarted next time).
        """
        if req.kind not in KINDS:
            raise ValueError(f"unknown site request {req.kind!r}; one of {KINDS}")
        with self._lock:
            if self._closed:
                raise Unavailable("the server is shutting down; the site worker is stopped")
            if self._child is None or not self._child.is_alive():
                self._reset()
                self._child = Child(_serve_sites, name="site worker",
                                    reraise=(EuropaNavError,), grace_s=STOP_GRACE_S)
                self._child.start()
            try:
                return self._child.call(req, limit_s)
            except ChildTimeout as exc:
                self._reset()
                raise Unavailable(f"the site worker gave no answer within {limit_s:.0f} s and "
                                  "was restarted; retry") from exc
            except ChildCrashed as exc:
                self._reset()
                raise Unavailable(f"the site worker died ({describe_exit(exc.exitcode)}); it "
                                  "restarts on the next request: retry") from exc

    def _reset(self) -> None:
        if self._child is not None:
            self._child.kill()
            self._child.close()
        self._child = None

    def close(self) -> None:
        """Stop the worker (killed if it does not end within its grace), even in the middle
        of a request (a map build may take minutes): that request gets Unavailable."""
        self._closed = True
        child = self._child
        if child is not None and child.is_alive():
            child.stop()  # thread-safe; kills past the grace, which ends a running call
        if self._lock.acquire(timeout=STOP_GRACE_S + 5.0):
            try:
                self._reset()
            finally:
                self._lock.release()
