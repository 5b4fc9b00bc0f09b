"""TerrainMap of a DEM (height grid): fully observed, exact distances near the surface."""

from __future__ import annotations

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.mapping.esdf import signed_distance
from server.autonomy.mapping.grid import GridSpec
from server.autonomy.mapping.voxels import FREE, OCCUPIED, MapFields

# Voxels closer than this many voxels to the surface get exact mesh distances.
EXACT_BAND_VOXELS = 4


def dem_mesh(heights: np.ndarray, resolution_m: float, origin_xy: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of the DEM: vertex ``i ny + j`` at node (i, j), two triangles per cell."""
    nx, ny = heights.shape
    xs = origin_xy[0] + resolution_m * np.arange(nx)
    ys = origin_xy[1] + resolution_m * np.arange(ny)
    verts = np.stack(
        [np.repeat(xs, ny), np.tile(ys, nx), heights.ravel()], axis=1
    ).astype(np.float64)
    i = np.arange(nx - 1)[:, None]
    j = np.arange(ny - 1)[None, :]
    v00 = (i * ny + j).ravel()
    tris = np.concatenate(
        [np.stack([v00, v00 + ny, v00 + ny + 1], 1), np.stack([v00, v00 + ny + 1, v00 + 1], 1)]
    )
    return verts, tris.astype(np.int64)


def observed_dem_mesh(heights: np.ndarray, resolution_m: float,
                      origin_xy: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """``dem_mesh`` of a height grid with NaN (unobserved) nodes: only the triangles whose
    three corners are observed, and only the vertices they use (renumbered)."""
    h = np.asarray(heights, dtype=float)
    verts, tris = dem_mesh(np.nan_to_num(h, nan=0.0), resolution_m, origin_xy)
    tris = tris[np.isfinite(h).ravel()[tris].all(axis=1)]
    used = np.unique(tris)
    index = np.full(len(verts), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    return verts[used], index[tris]


def _carry_band_offset(
    sdf: np.ndarray, ii: np.ndarray, jj: np.ndarray, kk: np.ndarray, diff: np.ndarray, trunc: float
) -> None:
    """Shift each column above / below the exact band by the band edge's correction.

    The voxel EDT puts the surface on voxel faces (up to half a voxel off); the exact band
    measures that offset per column, and carrying it outward keeps the field continuous and
    exact for planar ground.
    """
    nx, ny, nz = sdf.shape
    col = ii * ny + jj
    k = np.arange(nz)
    for upper in (True, False):
        sel = sdf[ii, jj, kk] > 0 if upper else sdf[ii, jj, kk] < 0
        c, kb, db = col[sel], kk[sel], diff[sel]
        if c.size == 0:
            continue
        if upper:  # last (highest k) entry of each column
            c, kb, db = c[::-1], kb[::-1], db[::-1]
        uc, first = np.unique(c, return_index=True)
        edge = np.full(nx * ny, -1 if upper else nz, dtype=np.int64)
        bias = np.zeros(nx * ny, dtype=np.float32)
        edge[uc] = kb[first]
        bias[uc] = db[first]
        edge2, bias2 = edge.reshape(nx, ny, 1), bias.reshape(nx, ny, 1)
        has = (edge2 >= 0) & (edge2 < nz)
        beyond = (k[None, None, :] > edge2) if upper else (k[None, None, :] < edge2)
        sdf += np.where(beyond & has, bias2, np.float32(0))
    np.clip(sdf, -trunc, trunc, out=sdf)


def heightfield_fields(
    heights: np.ndarray,
    resolution_m: float,
    origin_xy: tuple[float, float] = (0.0, 0.0),
    truncation_m: float = 1.0,
) -> MapFields:
    """The TerrainMap keyword arguments of :meth:`TerrainMap.from_heightfield` (see there)."""
    import open3d as o3d  # heavy (about 3 s): loaded when a DEM map is first built

    h = np.asarray(heights, dtype=np.float64)
    if h.ndim != 2 or min(h.shape) < 2:
        raise InvalidInput(f"heights must be a 2-D grid of at least 2 x 2, got shape {h.shape}")
    if not np.all(np.isfinite(h)):
        raise InvalidInput("heights contain NaN or inf; fill the holes first")
    if not (resolution_m > 0 and truncation_m > 0):
        raise InvalidInput("resolution_m and truncation_m must be positive")
    nx, ny = h.shape
    pad = truncation_m + resolution_m
    lo = np.array([origin_xy[0], origin_xy[1], h.min() - pad])
    hi = np.array([origin_xy[0] + (nx - 1) * resolution_m, origin_xy[1] + (ny - 1) * resolution_m, h.max() + pad])
    grid = GridSpec.covering(lo, hi, resolution_m)
    grid.check_memory()
    zs = grid.centres_z()
    inside = zs[None, None, :] < h[:, :, None]
    sdf = signed_distance(inside, resolution_m, truncation_m)
    state = np.where(inside, np.uint8(OCCUPIED), np.uint8(FREE))

    verts, tris = dem_mesh(h, resolution_m, origin_xy)
    near = np.abs(sdf) < EXACT_BAND_VOXELS * resolution_m
    ii, jj, kk = np.nonzero(near)
    if ii.size:
        pts = np.stack(
            [origin_xy[0] + ii * resolution_m, origin_xy[1] + jj * resolution_m, zs[kk]], axis=1
        ).astype(np.float32)
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(
            o3d.core.Tensor.from_numpy(verts.astype(np.float32)),
            o3d.core.Tensor.from_numpy(tris.astype(np.uint32)),
        )
        d = scene.compute_distance(o3d.core.Tensor.from_numpy(pts)).numpy()
        exact = np.where(inside[ii, jj, kk], -d, d)
        _carry_band_offset(sdf, ii, jj, kk, exact - sdf[ii, jj, kk], truncation_m)
        sdf[ii, jj, kk] = exact

    gx, gy = np.gradient(h, resolution_m)
    normals = np.stack([-gx, -gy, np.ones_like(h)], axis=2).reshape(-1, 3)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return MapFields(
        resolution_m=float(resolution_m),
        origin=np.asarray(grid.origin),
        sdf=sdf,
        state=state,
        truncation_m=float(truncation_m),
        surface_points=verts,
        surface_normals=normals,
        metadata={"source": "heightfield", "shape": list(grid.shape)},
    )
