"""Small synthetic terrain meshes for the simulator tests (heightfields and boxes in G)."""

from __future__ import annotations

import numpy as np

from server.sim.site import FragilePatch, Site


def heightfield_mesh(heights: np.ndarray, resolution_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Grid heights (nx, ny) at x = i res, y = j res -> (vertices, triangles), z up, CCW from above."""
    nx, ny = heights.shape
    xs, ys = np.meshgrid(np.arange(nx) * resolution_m, np.arange(ny) * resolution_m, indexing="ij")
    verts = np.column_stack([xs.ravel(), ys.ravel(), heights.ravel()])
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    tris = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])]).astype(np.int32)
    return verts, tris


def box_mesh(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """A closed axis-aligned box from corner lo to corner hi (m)."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)
    t = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]], np.int32)
    return v, t


def make_site(heights: np.ndarray, resolution_m: float, extra: list[tuple[np.ndarray, np.ndarray]] = (),  # type: ignore[assignment]
              fragile: tuple[FragilePatch, ...] = ()) -> Site:
    """A Site from a heightfield plus extra closed meshes (posts, caps)."""
    v, t = heightfield_mesh(heights, resolution_m)
    for ev, et in extra:
        t = np.vstack([t, et + len(v)])
        v = np.vstack([v, ev])
    size = (heights.shape[0] - 1) * resolution_m
    return Site(site_id=0, seed=0, size_m=size, vertices=v, triangles=t.astype(np.int32), fragile=fragile)


def flat(size_m: float = 12.0, res: float = 0.1) -> np.ndarray:
    n = int(round(size_m / res)) + 1
    return np.zeros((n, n))


def step(size_m: float, res: float, x_step: float, height_m: float) -> np.ndarray:
    h = flat(size_m, res)
    xs = np.arange(h.shape[0]) * res
    h[xs >= x_step, :] = height_m
    return h
