"""Fast batched queries on a TerrainMap's voxel grids, tuned for settling.

``TerrainMap`` already answers ``distance`` and ``observed``; settling asks millions of
these per second, so this class keeps flat, contiguous copies of the grids and a column
grid of the resting height of a wheel sphere on the column tops (the highest occupied
voxel of each (i, j) column), from which each wheel's sphere trace starts.

All points are in the map frame G (m); voxel (i, j, k) has its centre at
``origin + (i, j, k) * resolution_m``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.ndimage import grey_dilation, maximum_filter

from server.autonomy.keep_out_grid import changed_columns, write_pillars

UNOBSERVED_STATE = 0
FREE_STATE = 1
OCCUPIED_STATE = 2


class SdfLookup:
    """Trilinear signed distance and nearest-voxel state lookups on one map.

    Args:
        terrain_map: A TerrainMap (fields ``sdf``, ``state``, ``origin``, ``resolution_m``,
            ``truncation_m``), see INTERFACES.md.
        top_filter_radius_m: Radius (m) of the sphere whose resting height over the column
            tops is precomputed (the wheel radius), from which wheel traces start.
    """

    def __init__(self, terrain_map: Any, top_filter_radius_m: float) -> None:
        sdf = np.asarray(terrain_map.sdf, dtype=np.float32)
        self.shape = np.array(sdf.shape, dtype=np.int64)
        self.resolution_m = float(terrain_map.resolution_m)
        self.origin = np.asarray(terrain_map.origin, dtype=float).reshape(3)
        self.truncation_m = float(terrain_map.truncation_m)
        self._sdf_flat = np.ascontiguousarray(sdf).ravel()
        state = np.asarray(terrain_map.state, dtype=np.uint8)
        self._state_flat = np.ascontiguousarray(state).ravel()
        self._occ_near: dict[int, np.ndarray] = {}  # max-filtered occupancy, per radius
        self._occ_near_asked: dict[int, int] = {}  # block lookups asked before the filter
        nx, ny, nz = (int(s) for s in self.shape)
        self._strides = np.array([ny * nz, nz, 1], dtype=np.int64)
        sx, sy, sz = (int(v) for v in self._strides)
        # Corner offsets ordered (x, y, z) bits with x the most significant.
        self._corner_offsets = np.array(
            [ix * sx + iy * sy + iz * sz for ix in (0, 1) for iy in (0, 1) for iz in (0, 1)],
            dtype=np.int64,
        )
        self.bounds_min = self.origin - 0.5 * self.resolution_m
        self.bounds_max = self.origin + (self.shape - 0.5) * self.resolution_m
        self.top_filter_radius_m = float(top_filter_radius_m)
        self.sphere_rest_z, self.undercut_xy = column_grids(state, self.origin[2], self.resolution_m,
                                                            self.top_filter_radius_m)

    @property
    def column_filter_cells(self) -> int:
        """Half-width (columns) of the widest filter behind ``sphere_rest_z`` and
        ``undercut_xy``: a change in one column changes those grids within this many
        columns of it."""
        return int(np.ceil(self.top_filter_radius_m / self.resolution_m)) + 1

    def state_grid(self) -> np.ndarray:
        """(nx, ny, nz) view of the voxel states (no copy)."""
        return self._state_flat.reshape(tuple(int(v) for v in self.shape))

    def inside_xy(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where (x, y) lies inside the map's horizontal extent."""
        return (
            (x >= self.bounds_min[0]) & (x <= self.bounds_max[0])
            & (y >= self.bounds_min[1]) & (y <= self.bounds_max[1])
        )

    def may_undercut(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where the column at (x, y) (or one within a wheel radius) has an undercut."""
        i = np.clip(np.rint((x - self.origin[0]) / self.resolution_m).astype(np.int64), 0, self.shape[0] - 1)
        j = np.clip(np.rint((y - self.origin[1]) / self.resolution_m).astype(np.int64), 0, self.shape[1] - 1)
        return self.undercut_xy[i, j]

    def rest_z(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Estimated resting height (m) of a wheel sphere's centre at (x, y) from the
        column tops (nearest column); NaN over empty columns or outside the grid."""
        i = np.rint((x - self.origin[0]) / self.resolution_m).astype(np.int64)
        j = np.rint((y - self.origin[1]) / self.resolution_m).astype(np.int64)
        ok = (i >= 0) & (i < self.shape[0]) & (j >= 0) & (j < self.shape[1])
        out = np.full(np.shape(x), np.nan)
        out[ok] = self.sphere_rest_z[i[ok], j[ok]]
        return out

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Trilinear signed distance (m) at (..., 3) points; +truncation outside the grid."""
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 3)
        g = (flat - self.origin) * (1.0 / self.resolution_m)
        g = np.where(np.isfinite(g), g, -1.0)
        i0 = g.astype(np.int64)  # truncation == floor for the non-negative part we keep
        inside = np.all((g >= 0.0) & (i0 <= self.shape - 2), axis=1)
        out = np.full(len(flat), self.truncation_m)
        if not inside.all():
            g, i0 = g[inside], i0[inside]
        f = (g - i0).astype(np.float32)
        base = i0 @ self._strides
        corners = self._sdf_flat[base[:, None] + self._corner_offsets[None, :]]  # (M, 8)
        fx, fy, fz = f[:, 0:1], f[:, 1:2], f[:, 2:3]
        c = corners[:, 0:4] * (1 - fx) + corners[:, 4:8] * fx  # x interpolated, order (y,z)
        c2 = c[:, 0:2] * (1 - fy) + c[:, 2:4] * fy  # y interpolated, order (z)
        val = c2[:, 0] * (1 - fz[:, 0]) + c2[:, 1] * fz[:, 0]
        if inside.all():
            out[:] = val
        else:
            out[inside] = val
        return out.reshape(p.shape[:-1])

    def gradient(self, points: np.ndarray, step_m: float | None = None) -> np.ndarray:
        """Central-difference gradient of the trilinear distance (not normalised), (..., 3)."""
        h = self.resolution_m * 0.5 if step_m is None else float(step_m)
        p = np.asarray(points, dtype=float)
        offsets = np.eye(3) * h
        plus = self.distance(p[..., None, :] + offsets)
        minus = self.distance(p[..., None, :] - offsets)
        return (plus - minus) / (2.0 * h)

    def state(self, points: np.ndarray) -> np.ndarray:
        """Nearest-voxel state (uint8) at (..., 3) points; UNOBSERVED outside the grid."""
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 3)
        g = np.rint((flat - self.origin) / self.resolution_m)
        g = np.where(np.isfinite(g), g, -1.0)
        idx = g.astype(np.int64)
        inside = np.all((idx >= 0) & (idx < self.shape), axis=1)
        out = np.full(len(flat), UNOBSERVED_STATE, dtype=np.uint8)
        out[inside] = self._state_flat[idx[inside] @ self._strides]
        return out.reshape(p.shape[:-1])

    def occupied_near(self, points: np.ndarray, radius_vox: int = 2) -> np.ndarray:
        """True where any voxel within +-``radius_vox`` (a cube) of the point's voxel is OCCUPIED.

        The answer is that of looking up the ``(2 r + 1)^3`` block of voxels around each
        point. Blocks are looked up directly until the lookups asked for so far (per radius)
        exceed the grid's voxel count; from then on one lookup per point reads a
        max-filtered occupancy grid, built once. A fully observed survey map asks for few
        blocks and never pays for the filter; a sparse LiDAR map asks for many.
        Points whose block reaches outside the grid are always looked up block-wise.

        Args:
            points: (..., 3) points in G (m).
            radius_vox: Half-width of the cube in voxels.
        """
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 3)
        near = self._occ_near.get(radius_vox)
        if near is None:
            asked = self._occ_near_asked.get(radius_vox, 0) + len(flat) * (2 * radius_vox + 1) ** 3
            self._occ_near_asked[radius_vox] = asked
            if asked < self._state_flat.size:
                return self._block_occupied(flat, radius_vox).reshape(p.shape[:-1])
            occ = self._state_flat.reshape(tuple(int(v) for v in self.shape)) == OCCUPIED_STATE
            near = np.ascontiguousarray(
                maximum_filter(occ, size=2 * radius_vox + 1, mode="constant", cval=False)).ravel()
            self._occ_near[radius_vox] = near
        g = np.rint((flat - self.origin) / self.resolution_m)
        g = np.where(np.isfinite(g), g, -1.0e9)
        idx = g.astype(np.int64)
        inner = np.all((idx >= radius_vox) & (idx < self.shape - radius_vox), axis=1)
        out = np.zeros(len(flat), dtype=bool)
        out[inner] = near[idx[inner] @ self._strides]
        edge = np.flatnonzero(~inner)
        if edge.size:
            out[edge] = self._block_occupied(flat[edge], radius_vox)
        return out.reshape(p.shape[:-1])

    def _block_occupied(self, flat: np.ndarray, radius_vox: int) -> np.ndarray:
        """(M,) any OCCUPIED voxel in the cube of +-radius_vox voxels around each (M, 3) point."""
        r = np.arange(-radius_vox, radius_vox + 1)
        offs = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
        block = flat[:, None, :] + offs[None] * self.resolution_m
        return (self.state(block) == OCCUPIED_STATE).any(axis=1)

    def observed(self, points: np.ndarray) -> np.ndarray:
        """True where the nearest voxel is inside the grid and not UNOBSERVED."""
        return self.state(points) != UNOBSERVED_STATE


def column_grids(state: np.ndarray, origin_z: float, res: float, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The column grids of a block of voxel states: (sphere_rest_z, undercut_xy).

    ``sphere_rest_z``: (nx, ny) resting height of a sphere of ``radius_m`` (the wheel) over
    the column tops (the upper face of each column's highest occupied voxel), from which the
    wheel traces start; NaN where no column within the radius has one. ``undercut_xy``:
    (nx, ny) columns with observed free space under their top, grown by the radius plus a
    voxel: only there can a wheel drive under something. Filters use ``mode="nearest"``, so
    a block's values equal the whole map's farther than ``SdfLookup.column_filter_cells``
    from its edges (and at the map's own edges).
    """
    nz = state.shape[2]
    # Column top: z of the upper face of the highest occupied voxel; -inf if none.
    occ = state == OCCUPIED_STATE
    has = occ.any(axis=2)
    k_top = nz - 1 - np.argmax(occ[:, :, ::-1], axis=2)
    top = np.where(has, origin_z + (k_top + 0.5) * res, -np.inf)
    # Resting height of a sphere's centre above the columns: grey dilation of the
    # column tops with a spherical cap (an estimate; the ESDF trace refines it).
    r = float(radius_m)
    k = int(np.ceil(r / res))
    off = np.arange(-k, k + 1) * res
    d2 = off[:, None] ** 2 + off[None, :] ** 2
    footprint = d2 <= r * r + 1e-12
    cap = np.sqrt(np.clip(r * r - d2, 0.0, None))
    finite = np.where(has, top, -1e6)
    rest = grey_dilation(finite, footprint=footprint, structure=np.where(footprint, cap, 0.0),
                         mode="nearest")
    any_near = maximum_filter(has, footprint=footprint, mode="nearest")
    sphere_rest_z = np.where(any_near, rest, np.nan)
    # Columns with observed free space under their top (undercuts), grown by the sphere
    # radius plus a voxel. (Ray-built maps leave the terrain interior UNOBSERVED; that is
    # not a gap.) A free voxel with an occupied one at or above it: the lowest free voxel
    # lies at or below the highest occupied one (k_top). Two argmax passes instead of a
    # cumulative sum over the whole grid (~1 s per Planner on a 40 m map).
    free = state == FREE_STATE
    k_free = np.argmax(free, axis=2)
    undercut = has & free.any(axis=2) & (k_free <= k_top)
    grow = 2 * (k + 1) + 1
    return sphere_rest_z, maximum_filter(undercut, size=grow, mode="nearest")


def patched_column_grids(lookup: Any, keep_outs: Sequence[Any]) -> tuple[np.ndarray, np.ndarray]:
    """``lookup``'s (sphere_rest_z, undercut_xy) as they are with the pillars written in.

    Copies of the two (nx, ny) grids, recomputed (``sdf_lookup.column_grids``) only over each
    pillar's window grown by the filters' half-width, from a block of the states grown by it
    again with the pillars written into the block: equal to the grids of a lookup built on
    ``apply_keep_outs(map, keep_outs)``, without copying the 3-D grids.
    """
    h = int(lookup.column_filter_cells)
    shape = np.asarray(lookup.shape[:2])
    res, trunc, origin = float(lookup.resolution_m), float(lookup.truncation_m), lookup.origin
    rest, under = lookup.sphere_rest_z.copy(), lookup.undercut_xy.copy()
    state = lookup.state_grid()
    for lo, hi in changed_columns(keep_outs, origin, res, trunc, shape, grow=h):
        blo, bhi = np.maximum(lo - h, 0), np.minimum(hi + h, shape)
        block = state[blo[0]:bhi[0], blo[1]:bhi[1], :].copy()
        write_pillars(None, block, int(blo[0]), int(blo[1]), keep_outs, origin, res, trunc, shape,
                      OCCUPIED_STATE)
        r, u = column_grids(block, float(origin[2]), res, float(lookup.top_filter_radius_m))
        a, b = lo - blo, hi - blo
        rest[lo[0]:hi[0], lo[1]:hi[1]] = r[a[0]:b[0], a[1]:b[1]]
        under[lo[0]:hi[0], lo[1]:hi[1]] = u[a[0]:b[0], a[1]:b[1]]
    return rest, under
