"""``generate_site``: seeded procedural terrain of the paper's three site types.

The heightfield is the sum of a smooth base, the cracked crust (plates, rims, cracks), a fine
texture and the features (nodules/pinnacles; ridges on site 3, max-combined). Site 3 adds
undercut plates as closed slab meshes. Everything is vectorised numpy/scipy on the node
grid; the same (site_id, seed, size_m, resolution_m) always gives the same Site.
"""

from __future__ import annotations

import math
import time

import numpy as np

from server.autonomy.errors import InvalidInput
from server.sim.site import Site
from server.sim.sites.crust import crust_plates
from server.sim.sites.fields import SiteGrid, fractal_noise, smooth_noise
from server.sim.sites.goals import goal_ground
from server.sim.sites.heightfield import heightfield_mesh
from server.sim.sites.missions import drivability, drivable_candidates, place_fragile, plan_mission
from server.sim.sites.nodules import sample_nodules, stamp_nodules
from server.sim.sites.profiles import SITE_PROFILES
from server.sim.sites.ridges import rasterise_ridges, sample_ridges
from server.sim.sites.slabs import merge_meshes, slab_mesh
from server.sim.sites.stats import (
    height_histogram,
    measure_overhangs,
    mesh_sha256,
    roughness_m,
    summary,
)
from server.sim.sites.undercuts import place_undercuts

# Bump whenever the terrain a given (site_id, seed, size, resolution) produces changes, so
# caches keyed on those arguments (e.g. survey maps) can tell they are stale.
GENERATOR_VERSION = 3
MIN_SIZE_M = 5.0
MAX_SIZE_M = 100.0
MIN_RESOLUTION_M = 0.02
MAX_RESOLUTION_M = 0.5


def validate_site_args(site_id: int, seed: int, size_m: float, resolution_m: float) -> SiteGrid:
    """Check the arguments of :func:`generate_site`; returns the grid.

    Raises:
        InvalidInput: Unknown site id, size outside [5, 100] m, bad resolution or seed.
    """
    if isinstance(site_id, bool) or not isinstance(site_id, int | np.integer) or site_id not in SITE_PROFILES:
        raise InvalidInput(
            f"unknown site id {site_id!r}: use 1 (benign), 2 (rough) or 3 (ridges)"
        )
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidInput(f"seed must be a non-negative integer, got {seed!r}; use e.g. 0")
    if not (isinstance(size_m, int | float) and math.isfinite(size_m)) or not (
        MIN_SIZE_M <= size_m <= MAX_SIZE_M
    ):
        raise InvalidInput(
            f"site size {size_m!r} m is out of range: use {MIN_SIZE_M:g} to {MAX_SIZE_M:g} m"
        )
    if not (isinstance(resolution_m, int | float) and math.isfinite(resolution_m)) or not (
        MIN_RESOLUTION_M <= resolution_m <= MAX_RESOLUTION_M
    ):
        raise InvalidInput(
            f"resolution {resolution_m!r} m is out of range: use {MIN_RESOLUTION_M:g} to "
            f"{MAX_RESOLUTION_M:g} m (0.05 m is the default)"
        )
    n = int(round(size_m / resolution_m)) + 1
    if n > 5001:
        raise InvalidInput(
            f"{size_m:g} m at {resolution_m:g} m is {n} x {n} nodes (> 5001 x 5001); use a "
            "coarser resolution or a smaller site"
        )
    return SiteGrid(float(size_m), float(resolution_m))


def generate_site(site_id: int, seed: int = 0, size_m: float = 40.0, resolution_m: float = 0.05) -> Site:
    """Generate a terrain site.

    Args:
        site_id: 1 benign, 2 rough, 3 ridges (paper IV, Fig. 4).
        seed: Random seed; the same arguments always give the same Site.
        size_m: Side of the square site (m), 5 to 100; the site spans x, y in [0, size_m].
        resolution_m: Heightfield node spacing (m), 0.02 to 0.5.

    Returns:
        The Site: mesh in G (heightfield plus slab overhangs), fragile patches, a suggested
        mission and ``stats`` (see ``server.sim.sites.stats``; also ``heightfield`` keys).

    Raises:
        InvalidInput: Bad site id, seed, size or resolution (the message says the valid range).
    """
    grid = validate_site_args(site_id, seed, size_m, resolution_m)
    prof = SITE_PROFILES[int(site_id)]
    root = np.random.SeedSequence([int(seed), int(site_id)])
    rngs = [np.random.default_rng(s) for s in root.spawn(8)]
    t0 = time.perf_counter()
    timings: dict[str, float] = {}

    last = t0

    def lap(name: str) -> None:
        nonlocal last
        now = time.perf_counter()
        timings[name] = round(now - last, 3)
        last = now

    base = prof.base_relief_m * fractal_noise(rngs[0], grid, prof.base_scale_m, 3)
    base += prof.micro_relief_m * smooth_noise(rngs[0], grid, 0.1)
    lap("base_s")
    crust = crust_plates(rngs[1], grid, prof.crust)
    crust_surface = base + crust.heights_m
    lap("crust_s")
    features = np.zeros(grid.shape)
    ridge_layer = None
    ridge_samples = None
    if prof.ridges is not None:
        ridge_samples = sample_ridges(rngs[2], grid.size_m, prof.ridges, grid.resolution_m / 2)
        ridge_layer = rasterise_ridges(grid, ridge_samples, smooth_noise(rngs[2], grid, 0.6))
        features = ridge_layer.heights_m
    lap("ridges_s")
    nodules = sample_nodules(rngs[3], grid.size_m, prof.nodules).snapped(grid.resolution_m)
    if ridge_layer is not None and len(nodules):
        ci = grid.to_index(nodules.xy_m)
        clear = ridge_layer.distance_m[ci[:, 0], ci[:, 1]] > 1.6 + nodules.radius_m
        nodules = nodules.keep(clear)
    lump = smooth_noise(rngs[3], grid, 0.12)
    nodule_field = stamp_nodules(rngs[3], grid, nodules, lump)
    features = np.maximum(features, nodule_field)
    heights = crust_surface + features
    lap("nodules_s")
    slabs = []
    if prof.slabs is not None and ridge_samples is not None and ridge_layer is not None:
        slabs = place_undercuts(rngs[4], grid, ridge_samples, ridge_layer, heights, prof.slabs)
    over = measure_overhangs(grid, heights, slabs)
    overhung = over.pop("_mask")
    lap("overhangs_s")
    hv, ht = heightfield_mesh(heights, grid.resolution_m)
    vertices, triangles = merge_meshes([(hv, ht)] + [slab_mesh(s) for s in slabs])
    lap("mesh_s")
    keepout = np.asarray(overhung, dtype=bool).copy()
    for s in slabs:  # whole plate footprint, not just the overhung part
        lo = np.clip(np.floor(s.polygon_xy_m.min(axis=0) / grid.resolution_m).astype(int), 0, grid.n - 1)
        hi = np.clip(np.ceil(s.polygon_xy_m.max(axis=0) / grid.resolution_m).astype(int), 0, grid.n - 1)
        keepout[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1] = True
    drv = drivability(grid, heights, keepout)
    cand = drivable_candidates(drv, grid.size_m, prof.drivable_relief_m)
    mission = plan_mission(rngs[5], cand, grid.size_m)
    n_fragile = max(1, int(round(prof.fragile_per_100m2 * grid.size_m**2 / 100.0)))
    fragile = place_fragile(rngs[6], cand, drv, n_fragile, mission, prof.drivable_relief_m)
    lap("mission_s")

    ci = grid.to_index(nodules.xy_m)
    peak = nodule_field[ci[:, 0], ci[:, 1]] if len(nodules) else np.zeros(0)
    margin_blocks = drv.centres_m().reshape(-1, 2)
    inside = np.all(
        (margin_blocks >= 2.0) & (margin_blocks <= grid.size_m - 2.0), axis=1
    )
    relief_inside = drv.relief_m.ravel()[inside]
    slab_tops = [s.z_top_m - float(crust_surface[tuple(grid.to_index(s.polygon_xy_m.mean(axis=0, keepdims=True))[0])]) for s in slabs]
    stats: dict[str, object] = {
        "site_name": prof.name,
        "generator_version": GENERATOR_VERSION,
        "size_m": grid.size_m,
        "resolution_m": grid.resolution_m,
        "grid_nodes": [grid.n, grid.n],
        "n_vertices": int(len(vertices)),
        "n_triangles": int(len(triangles)),
        "height_m": summary(heights.ravel()),
        "height_histogram": height_histogram(heights),
        "roughness_m": round(roughness_m(grid, heights), 4),
        "n_plates": crust.n_plates,
        "crust_rim_max_m": round(crust.rim_max_m, 4),
        "n_nodules": int(np.count_nonzero(~nodules.pinnacle)),
        "n_pinnacles": int(np.count_nonzero(nodules.pinnacle)),
        "nodule_density_per_m2": round(len(nodules) / grid.size_m**2, 4),
        "nodule_height_m": summary(peak[~nodules.pinnacle]),
        "pinnacle_height_m": summary(peak[nodules.pinnacle]),
        "n_ridges": int(ridge_samples.n_ridges) if ridge_samples is not None else 0,
        "ridge_height_m": summary(ridge_layer.crest_m if ridge_layer is not None else np.zeros(0)),
        "n_slabs": len(slabs),
        **over,
        "max_feature_height_m": round(float(max([float(features.max())] + slab_tops)), 4),
        "drivable_fraction": round(float(np.mean(relief_inside <= prof.drivable_relief_m)), 4)
        if relief_inside.size
        else 0.0,
        "n_fragile": len(fragile),
        "slabs": [s.to_dict() for s in slabs],
        "timings_s": timings,
    }
    stats["generation_s"] = round(time.perf_counter() - t0, 3)
    stats["mesh_sha256"] = mesh_sha256(vertices, triangles)
    return Site(
        site_id=int(site_id),
        seed=int(seed),
        size_m=grid.size_m,
        vertices=vertices,
        triangles=triangles,
        fragile=fragile,
        mission=mission,
        stats=stats,
        heightfield_m=heights,
        resolution_m=grid.resolution_m,
        drivable_xy=goal_ground(cand[:, :2], fragile),
    )
