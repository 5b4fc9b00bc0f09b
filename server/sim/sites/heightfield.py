"""Triangle meshes of height grids (world frame G, z up, metres).

A height grid ``heights[i, j]`` is the terrain height at ``x = xs[i]``, ``y = ys[j]``. Each grid
cell becomes two triangles, wound counter-clockwise seen from above (normals point up, +z).
Vertex ``k = i * ny + j`` sits at grid node ``(i, j)``.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.errors import InvalidInput


def grid_triangles(nx: int, ny: int) -> np.ndarray:
    """Triangles of an ``nx`` x ``ny`` node grid (vertex ``i * ny + j``), CCW seen from above.

    Args:
        nx: Number of grid nodes along x (>= 2).
        ny: Number of grid nodes along y (>= 2).

    Returns:
        (2 (nx-1) (ny-1), 3) int32 vertex indices.
    """
    if nx < 2 or ny < 2:
        raise InvalidInput(f"a height grid needs at least 2 x 2 nodes, got {nx} x {ny}")
    if nx * ny >= np.iinfo(np.int32).max:
        raise InvalidInput(f"height grid {nx} x {ny} has too many nodes for int32 indices")
    i = np.arange(nx - 1, dtype=np.int32)[:, None]
    j = np.arange(ny - 1, dtype=np.int32)[None, :]
    v00 = (i * ny + j).ravel()
    v10 = v00 + ny
    v01 = v00 + 1
    v11 = v10 + 1
    tris = np.empty((2 * v00.size, 3), dtype=np.int32)
    tris[0::2] = np.stack([v00, v10, v11], axis=1)
    tris[1::2] = np.stack([v00, v11, v01], axis=1)
    return tris


def grid_mesh(
    xs_m: np.ndarray, ys_m: np.ndarray, heights_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mesh of a height grid on (possibly non-uniform) node coordinates.

    Repeating an x (or y) coordinate makes a zero-width cell whose two triangles form a truly
    vertical face (used for steps); its normals still point outward (toward the lower side).

    Args:
        xs_m: (nx,) non-decreasing node x coordinates in G (m).
        ys_m: (ny,) non-decreasing node y coordinates in G (m).
        heights_m: (nx, ny) finite node heights in G (m).

    Returns:
        ``(vertices, triangles)``: (nx ny, 3) float64 and (2 (nx-1)(ny-1), 3) int32.
    """
    xs = np.asarray(xs_m, dtype=np.float64)
    ys = np.asarray(ys_m, dtype=np.float64)
    h = np.asarray(heights_m, dtype=np.float64)
    if xs.ndim != 1 or ys.ndim != 1 or h.shape != (xs.size, ys.size):
        raise InvalidInput(
            f"heights must have shape (len(xs), len(ys)) = ({xs.size}, {ys.size}), got {h.shape}"
        )
    if np.any(np.diff(xs) < 0) or np.any(np.diff(ys) < 0):
        raise InvalidInput("grid coordinates must be non-decreasing")
    if not np.all(np.isfinite(h)):
        raise InvalidInput("heights contain NaN or inf; fill holes before meshing")
    tris = grid_triangles(xs.size, ys.size)
    verts = np.empty((xs.size * ys.size, 3), dtype=np.float64)
    verts[:, 0] = np.repeat(xs, ys.size)
    verts[:, 1] = np.tile(ys, xs.size)
    verts[:, 2] = h.ravel()
    return verts, tris


def heightfield_mesh(
    heights: np.ndarray,
    resolution_m: float,
    origin_xy: tuple[float, float] = (0.0, 0.0),
) -> tuple[np.ndarray, np.ndarray]:
    """Mesh of a regular height grid (a DEM).

    Args:
        heights: (nx, ny) heights in G (m); ``heights[i, j]`` is at
            ``(origin_x + i * resolution_m, origin_y + j * resolution_m)``.
        resolution_m: Grid spacing (m), > 0.
        origin_xy: (x, y) of node (0, 0) in G (m).

    Returns:
        ``(vertices, triangles)``: (nx ny, 3) float64 vertices and (2 (nx-1)(ny-1), 3) int32
        triangles, counter-clockwise seen from above.

    Raises:
        InvalidInput: Not a 2-D grid of at least 2 x 2 finite heights, or a bad resolution.
    """
    h = np.asarray(heights, dtype=np.float64)
    if h.ndim != 2:
        raise InvalidInput(f"heights must be a 2-D (nx, ny) array, got shape {h.shape}")
    if not (np.isfinite(resolution_m) and resolution_m > 0):
        raise InvalidInput(f"resolution_m must be a positive number, got {resolution_m}")
    x0, y0 = (float(v) for v in origin_xy)
    xs = x0 + resolution_m * np.arange(h.shape[0])
    ys = y0 + resolution_m * np.arange(h.shape[1])
    return grid_mesh(xs, ys, h)
