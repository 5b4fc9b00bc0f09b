"""Small synthetic sites for tests and demos (site_id 0): flat, step, undercut, nodule field.

All span x, y in [0, size_m] with z up (G, metres). ``stats["scenario"]`` names the scenario
and the other ``stats`` keys give its geometry (step position, plate edge, ...), so tests can
aim at the feature. Missions have one goal straight across the feature.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.errors import InvalidInput
from server.sim.site import Site, SiteMission
from server.sim.sites.fields import SiteGrid, smooth_noise
from server.sim.sites.heightfield import grid_mesh, heightfield_mesh
from server.sim.sites.nodules import NoduleParams, sample_nodules, stamp_nodules
from server.sim.sites.slabs import Slab, merge_meshes, slab_mesh
from server.sim.sites.stats import measure_overhangs, mesh_sha256

SCENARIO_SITE_ID = 0


def _grid(size_m: float, resolution_m: float, min_size_m: float = 4.0) -> SiteGrid:
    if not (np.isfinite(size_m) and min_size_m <= size_m <= 100.0):
        raise InvalidInput(f"scenario size {size_m} m is out of range: use {min_size_m:g} to 100 m")
    if not (np.isfinite(resolution_m) and 0.01 <= resolution_m <= 0.5):
        raise InvalidInput(f"resolution {resolution_m} m is out of range: use 0.01 to 0.5 m")
    return SiteGrid(float(size_m), float(resolution_m))


def _site(
    grid: SiteGrid,
    heights: np.ndarray,
    mesh: tuple[np.ndarray, np.ndarray],
    mission: SiteMission | None,
    stats: dict[str, object],
) -> Site:
    v, t = mesh
    stats = {"size_m": grid.size_m, "resolution_m": grid.resolution_m, "n_vertices": len(v),
             "n_triangles": len(t), "mesh_sha256": mesh_sha256(v, t), **stats}
    return Site(SCENARIO_SITE_ID, 0, grid.size_m, v, t, (), mission, stats, heights, grid.resolution_m)


def flat_site(size_m: float = 10.0, resolution_m: float = 0.05, height_m: float = 0.0) -> Site:
    """A flat square at ``z = height_m``; mission across the middle along +x."""
    grid = _grid(size_m, resolution_m)
    h = np.full(grid.shape, float(height_m))
    c = grid.size_m / 2
    mission = SiteMission((2.0, c, 0.0), ((grid.size_m - 2.0, c),))
    return _site(grid, h, heightfield_mesh(h, grid.resolution_m), mission, {"scenario": "flat"})


def step_site(step_height_m: float = 0.3, size_m: float = 10.0, resolution_m: float = 0.05) -> Site:
    """Flat ground with one straight step across x at ``x = size_m / 2`` (a line along y).

    The face is truly vertical (the node column at the step appears twice, low then high).
    Ground is ``z = 0`` for ``x < size_m / 2`` and ``z = step_height_m`` beyond (negative:
    a step down). Mission: from 3 m before the step to 3 m after it, along +x.
    """
    if not (np.isfinite(step_height_m) and abs(step_height_m) <= 1.5):
        raise InvalidInput(f"step height {step_height_m} m is out of range: use -1.5 to 1.5 m")
    grid = _grid(size_m, resolution_m, min_size_m=6.0)
    xs = grid.coords_m
    k = grid.n // 2
    step_x = round(float(xs[k]), 6)
    h = np.where(xs >= step_x, float(step_height_m), 0.0)
    xs2 = np.concatenate([xs[: k + 1], xs[k:]])
    h2 = np.concatenate([h[:k], [0.0], h[k:]])
    mesh = grid_mesh(xs2, xs, np.repeat(h2[:, None], grid.n, axis=1))
    dem = np.repeat(h[:, None], grid.n, axis=1)
    c = grid.size_m / 2
    mission = SiteMission((step_x - 3.0, c, 0.0), ((step_x + 3.0, c),))
    stats = {"scenario": "step", "step_x_m": step_x, "step_height_m": float(step_height_m)}
    return _site(grid, dem, mesh, mission, stats)


def undercut_site(
    size_m: float = 12.0,
    resolution_m: float = 0.05,
    clearance_m: float = 0.18,
    thickness_m: float = 0.10,
    overhang_m: float = 0.45,
    width_m: float = 4.0,
) -> Site:
    """One undercut plate: drive under its edge from -x, or climb a ramp to it from +x.

    Along x: flat ground (z = 0) up to a vertical face at ``face_x = 0.45 size_m``; a plateau
    of height ``clearance_m + thickness_m`` for 1.5 m; a ramp back down to 0 over 2.5 m. The
    plate (``width_m`` wide in y, centred) is flush with the plateau top, embedded 0.3 m in
    it and standing ``overhang_m`` out over the low ground, its underside ``clearance_m`` up:
    a wheel (radius 0.125 m) coming from -x gets its top under the edge. Mission: from the
    low side (-x) across to beyond the ramp.
    """
    for name, v, lo, hi in (("clearance_m", clearance_m, 0.02, 1.0), ("thickness_m", thickness_m, 0.02, 0.5),
                            ("overhang_m", overhang_m, 0.05, 2.0), ("width_m", width_m, 0.2, 50.0)):
        if not (np.isfinite(v) and lo <= v <= hi):
            raise InvalidInput(f"undercut_site {name}={v} is out of range: use {lo} to {hi}")
    grid = _grid(size_m, resolution_m, min_size_m=8.0)
    if width_m > grid.size_m - 1.0:
        raise InvalidInput(f"plate width {width_m} m does not fit in a {size_m} m site")
    xs = grid.coords_m
    k = int(round(0.45 * grid.size_m / grid.resolution_m))
    face_x = round(float(xs[k]), 6)
    top = clearance_m + thickness_m
    plateau_end, ramp_end = round(face_x + 1.5, 6), round(face_x + 4.0, 6)
    h = np.where(xs >= face_x, top, 0.0)
    ramp = (xs > plateau_end) & (xs < ramp_end)
    h[ramp] = top * (ramp_end - xs[ramp]) / (ramp_end - plateau_end)
    h[xs >= ramp_end] = 0.0
    xs2 = np.concatenate([xs[: k + 1], xs[k:]])
    h2 = np.concatenate([h[:k], [0.0], h[k:]])
    ground = grid_mesh(xs2, xs, np.repeat(h2[:, None], grid.n, axis=1))
    c = grid.size_m / 2
    edge_x = round(face_x - overhang_m, 6)
    poly = np.array([[edge_x, c - width_m / 2], [face_x + 0.3, c - width_m / 2],
                     [face_x + 0.3, c + width_m / 2], [edge_x, c + width_m / 2]])
    slab = Slab(poly, float(clearance_m), float(top))
    mesh = merge_meshes([ground, slab_mesh(slab)])
    dem = np.repeat(h[:, None], grid.n, axis=1)
    over = measure_overhangs(grid, dem, [slab])
    over.pop("_mask")
    under_start = (round(edge_x - 2.5, 3), c, 0.0)
    ramp_start = (round(min(ramp_end + 2.0, grid.size_m - 2.0), 3), c, float(np.pi))
    mission = SiteMission(under_start, ((ramp_start[0], c),))
    stats = {
        "scenario": "undercut", "face_x_m": face_x, "edge_x_m": edge_x, "plateau_height_m": top,
        "clearance_m": float(clearance_m), "ramp_x_m": [plateau_end, ramp_end],
        "under_side_start": under_start, "ramp_side_start": ramp_start,
        "n_slabs": 1, "slabs": [slab.to_dict()], **over,
    }
    return _site(grid, dem, mesh, mission, stats)


def nodule_field_site(
    size_m: float = 12.0,
    density_per_m2: float = 0.5,
    height_m: tuple[float, float] = (0.1, 0.3),
    radius_m: tuple[float, float] = (0.2, 0.45),
    seed: int = 0,
    resolution_m: float = 0.05,
) -> Site:
    """Flat ground covered with lumpy nodules, clear 1.5 m around the start and goal.

    Mission along +x through the middle of the field.
    """
    if not (np.isfinite(density_per_m2) and 0.0 <= density_per_m2 <= 5.0):
        raise InvalidInput(f"nodule density {density_per_m2}/m^2 is out of range: use 0 to 5")
    if not (0.0 < height_m[0] <= height_m[1] <= 2.0 and 0.02 <= radius_m[0] <= radius_m[1] <= 3.0):
        raise InvalidInput(f"bad nodule height {height_m} m or radius {radius_m} m ranges")
    grid = _grid(size_m, resolution_m, min_size_m=6.0)
    rng = np.random.default_rng(seed)
    params = NoduleParams(density_per_m2=density_per_m2, height_m=height_m, radius_m=radius_m)
    nod = sample_nodules(rng, grid.size_m, params).snapped(grid.resolution_m)
    c = grid.size_m / 2
    start, goal = np.array([2.0, c]), np.array([grid.size_m - 2.0, c])
    d = np.minimum(np.linalg.norm(nod.xy_m - start, axis=1), np.linalg.norm(nod.xy_m - goal, axis=1))
    nod = nod.keep(d > 1.5 + nod.radius_m)
    h = stamp_nodules(rng, grid, nod, smooth_noise(rng, grid, 0.12))
    ci = grid.to_index(nod.xy_m)
    mission = SiteMission((2.0, c, 0.0), ((grid.size_m - 2.0, c),))
    stats = {
        "scenario": "nodule_field", "seed": seed, "n_nodules": len(nod),
        "nodule_density_per_m2": round(len(nod) / grid.size_m**2, 4),
        "nodule_height_m_max": round(float(h[ci[:, 0], ci[:, 1]].max()) if len(nod) else 0.0, 4),
        "nodules_xy_m": np.round(nod.xy_m, 3).tolist(),
    }
    site = _site(grid, h, heightfield_mesh(h, grid.resolution_m), mission, stats)
    site.seed = int(seed)
    return site
