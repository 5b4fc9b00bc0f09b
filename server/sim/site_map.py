"""Global map of a simulated site: survey the site mesh, integrate the rays, cache the map.

``load_or_build_site_map(site_id, seed, size_m, resolution_m)`` is what the planner bench,
the navigator and the API call: it returns the cached map from
``maps/cache/site{id}_seed{seed}_{size}m_{res}cm/`` or builds (and caches) it. The folder
also holds the ground-truth mesh as ``terrain_mesh.ply``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.mapping.integrator import IntegratorParams, VoxelIntegrator, grid_for_points
from server.autonomy.mapping.map_files import check_writable
from server.autonomy.mapping.stage_timer import peak_rss_mb
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.terrain_map import TerrainMap
from server.sim.raycast import MeshRaycaster
from server.sim.site import Site
from server.sim.sites import generate_site, save_site_mesh
from server.sim.sites.generate import GENERATOR_VERSION
from server.sim.survey import DEFAULT_STATION_SPACING_M, simulate_survey

# Bump when the map pipeline changes so stale caches are rebuilt.
MAP_CACHE_VERSION = 2  # 2: survey tripods keep clear of the mission points
MESH_FILE = "terrain_mesh.ply"
SITE_IDS = (1, 2, 3)
_STAGE_PREFIX = {"store": "integrate", "carve": "integrate", "surface_points": "esdf",
                 "inside_mask": "esdf", "edt": "esdf", "normals": "esdf"}
"""The build stage (``integrate_s`` or ``esdf_s``) each integrator timer stage belongs to."""


def default_cache_root() -> Path:
    """``maps/cache`` under the repository root (or ``$EUROPA_MAP_CACHE`` if set)."""
    env = os.environ.get("EUROPA_MAP_CACHE")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "maps" / "cache"


def cache_name(site_id: int, seed: int, size_m: float, resolution_m: float) -> str:
    """Folder name of a cached site map, e.g. ``site1_seed0_40m_5cm``."""
    return f"site{site_id}_seed{seed}_{size_m:g}m_{resolution_m * 100:g}cm"


@dataclass
class SiteMapBuild:
    """A built site map with its timings (s) and survey counts."""

    tmap: TerrainMap
    timings_s: dict[str, float] = field(default_factory=dict)
    stations: int = 0
    rays_cast: int = 0
    returns: int = 0


def build_site_map(
    site: Site,
    resolution_m: float = 0.05,
    truncation_m: float = 1.0,
    spacing_m: float = DEFAULT_STATION_SPACING_M,
    spec: RoverSpec = DEFAULT_SPEC,
    seed: int | None = None,
) -> SiteMapBuild:
    """Survey ``site`` from a station grid and integrate the returns into a TerrainMap.

    Args:
        site: The site (mesh in G, spanning [0, size_m]^2).
        resolution_m: Voxel edge (m).
        truncation_m: SDF truncation (m).
        spacing_m: Survey station spacing (m).
        spec: Rover spec (its ``survey`` scanner model is used).
        seed: Survey seed (station jitter, range noise); default the site's seed.
    """
    params = IntegratorParams(resolution_m=resolution_m, truncation_m=truncation_m)
    params.validate()
    s = site.seed if seed is None else seed
    # Fail before the survey if the grid cannot fit in memory.
    lo, hi = site.vertices.min(axis=0), site.vertices.max(axis=0)
    grid_for_points(np.stack([lo, hi]), params, (0.0, 0.0, site.size_m, site.size_m)).check_memory()
    t0, c0 = time.perf_counter(), time.process_time()
    rc = MeshRaycaster(site.vertices, site.triangles)
    mission_xy = None
    if site.mission is not None:
        mission_xy = np.array([site.mission.start[:2], *site.mission.goals], dtype=float)
    scan = simulate_survey(
        site.vertices, site.triangles, site.size_m, spec.survey, spacing_m=spacing_m, seed=s,
        raycaster=rc, keep_clear_xy=mission_xy,
    )
    del rc  # the mesh's BVH (about 0.4 GB at 100 m) is not needed past the survey
    t1, c1 = time.perf_counter(), time.process_time()
    survey_rss = peak_rss_mb()
    grid = grid_for_points(scan.bounds(), params, (0.0, 0.0, site.size_m, site.size_m))
    integ = VoxelIntegrator(grid, params)
    n_returns = scan.n_returns
    for k, origin in enumerate(scan.station_origins):
        integ.add_rays(origin, scan.station_returns[k])
        scan.station_returns[k] = np.zeros((0, 3), np.float32)  # freed before the ESDF
    t2, c2 = time.perf_counter(), time.process_time()
    meta = {
        "source": "survey",
        "site_id": site.site_id,
        "seed": site.seed,
        "size_m": site.size_m,
        "stations": [list(map(float, o)) for o in scan.station_origins],
        "cache_version": MAP_CACHE_VERSION,
        "generator_version": site.stats.get("generator_version"),
    }
    tmap = integ.finish(meta)
    t3, c3 = time.perf_counter(), time.process_time()
    timings = {
        "survey_s": t1 - t0,
        "integrate_s": t2 - t1,
        "esdf_s": t3 - t2,
        "map_s": t3 - t0,
        # CPU seconds of this process (all threads): comparable on a shared machine.
        "survey_cpu_s": c1 - c0,
        "integrate_cpu_s": c2 - c1,
        "esdf_cpu_s": c3 - c2,
        "map_cpu_s": c3 - c0,
        # Parts of the three (wall and CPU s): the survey's ray casting, then the
        # integrator's stages (its ``timer``).
        "survey_cast_s": scan.cast_s,
        "survey_cast_cpu_s": scan.cast_cpu_s,
        **{f"{part}_{name}{unit}": integ.timer.times.get(f"{name}{unit}", 0.0)
           for name, part in _STAGE_PREFIX.items() for unit in ("_s", "_cpu_s", "_peak_rss_mb")},
        "survey_peak_rss_mb": survey_rss,
    }
    tmap.metadata["timings_s"] = timings
    tmap.metadata["rays_cast"] = scan.rays_cast
    return SiteMapBuild(tmap, timings, len(scan.station_origins), scan.rays_cast, n_returns)


def validate_site_args(site_id: int, size_m: float, resolution_m: float) -> None:
    """Raise InvalidInput for a bad site id, size or resolution."""
    if site_id not in SITE_IDS:
        raise InvalidInput(f"site id must be one of {SITE_IDS}, got {site_id}")
    if not 5.0 <= size_m <= 100.0:
        raise InvalidInput(f"site size must be 5-100 m, got {size_m}")
    if not 0.0 < resolution_m <= 1.0:
        raise InvalidInput(f"resolution must be in (0, 1] m, got {resolution_m}")


def save_site_map(build: SiteMapBuild, site: Site, out_dir: Path) -> Path:
    """Write the map and the site's ground-truth mesh (``terrain_mesh.ply``) to ``out_dir``."""
    check_writable(out_dir)
    build.tmap.save(out_dir)
    save_site_mesh(site, out_dir / MESH_FILE)
    return out_dir


def load_or_build_site_map(
    site_id: int,
    seed: int = 0,
    size_m: float = 40.0,
    resolution_m: float = 0.05,
    cache_root: Path | None = None,
    rebuild: bool = False,
    maps_dir: Path | None = None,
) -> TerrainMap:
    """The cached global map of a generated site, built (and cached) on first use.

    Args:
        site_id: 1 benign, 2 rough, 3 ridges.
        seed: Site (and survey) seed.
        size_m: Site side (m), 5-100.
        resolution_m: Voxel edge (m).
        cache_root: Folder holding the cached maps (default :func:`default_cache_root`).
        rebuild: Build even if a cached map exists.
        maps_dir: A ``maps/`` folder; the cache is its ``cache/`` sub-folder (alternative
            to ``cache_root``).

    Returns:
        The map; ``metadata["cache_dir"]`` is its folder (with ``terrain_mesh.ply``).

    Raises:
        InvalidInput: bad site id, size or resolution.
        MapBuildError: the cache folder cannot be written, or memory is too small.
    """
    validate_site_args(site_id, size_m, resolution_m)
    if cache_root is not None:
        root = Path(cache_root)
    elif maps_dir is not None:
        root = Path(maps_dir) / "cache"
    else:
        root = default_cache_root()
    final = root / cache_name(site_id, seed, size_m, resolution_m)
    if not rebuild and (final / "map.npz").is_file():
        try:
            tmap = TerrainMap.load(final)
            if _cache_is_current(tmap.metadata):
                tmap.metadata["cache_dir"] = str(final)
                tmap.metadata["from_cache"] = True
                return tmap
        except MapBuildError:
            pass  # corrupt cache: rebuild below
    site = generate_site(site_id, seed=seed, size_m=size_m)
    build = build_site_map(site, resolution_m=resolution_m)
    check_writable(root)
    # Build into a private folder and rename, so concurrent builders never see half a map.
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=root))
    try:
        save_site_map(build, site, tmp)
        if final.exists():
            shutil.rmtree(final, ignore_errors=True)
        try:
            os.replace(tmp, final)
        except OSError:
            if not (final / "map.npz").is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    build.tmap.metadata["cache_dir"] = str(final)
    build.tmap.metadata["from_cache"] = False
    return build.tmap


def _cache_is_current(metadata: dict[str, object]) -> bool:
    """A cached map is reused only if both the map builder and the terrain generator match."""
    return (metadata.get("cache_version") == MAP_CACHE_VERSION
            and metadata.get("generator_version") == GENERATOR_VERSION)


def site_map_summary(tmap: TerrainMap) -> dict[str, object]:
    """Counts and fractions of a map for JSON summaries."""
    counts = tmap.counts()
    total = max(1, sum(counts.values()))
    occ_cols = np.any(tmap.state == 2, axis=2)
    return {
        "shape": list(tmap.shape),
        "resolution_m": tmap.resolution_m,
        "voxels": counts,
        "observed_fraction": 1.0 - counts["unobserved"] / total,
        "surface_column_fraction": float(occ_cols.mean()),
        "surface_points": int(len(tmap.surface_points)),
    }
