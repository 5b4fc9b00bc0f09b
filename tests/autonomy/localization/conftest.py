"""Small synthetic terrains for localization tests (fast: 16 m, 0.1 m DEM)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.terrain_map import TerrainMap
from server.sim.kinematic_drive import KinematicDrive

RES_M = 0.1


def rough_heights(size_m: float = 16.0, seed: int = 0) -> np.ndarray:
    """Rolling terrain plus nodules (0.05-0.3 m), like a salt flat with crust features."""
    rng = np.random.default_rng(seed)
    n = int(size_m / RES_M) + 1
    h = gaussian_filter(rng.normal(0, 1, (n, n)), 25) * 25.0
    h += gaussian_filter(rng.normal(0, 1, (n, n)), 6) * 3.0
    xs = np.arange(n) * RES_M
    x, y = np.meshgrid(xs, xs, indexing="ij")
    for _ in range(int(size_m * size_m / 8)):
        cx, cy = rng.uniform(0, size_m, 2)
        r, a = rng.uniform(0.15, 0.6), rng.uniform(0.05, 0.3)
        h += a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (r * r))
    return h


def heightfield_mesh(h: np.ndarray, res: float = RES_M) -> tuple[np.ndarray, np.ndarray]:
    nx, ny = h.shape
    x, y = np.meshgrid(np.arange(nx) * res, np.arange(ny) * res, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), h.ravel()], 1)
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    t = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int32)
    return v, t


class Terrain:
    def __init__(self, seed: int = 0, size_m: float = 16.0) -> None:
        self.size_m = size_m
        self.heights = rough_heights(size_m, seed)
        self.vertices, self.triangles = heightfield_mesh(self.heights)
        self.drive = KinematicDrive(DEFAULT_SPEC, self.vertices, self.triangles, seed=seed)
        self._map: TerrainMap | None = None

    @property
    def global_map(self) -> TerrainMap:
        if self._map is None:
            self._map = TerrainMap.from_heightfield(self.heights, RES_M)
        return self._map


@pytest.fixture(scope="session")
def terrain() -> Terrain:
    return Terrain(seed=0)


@pytest.fixture(scope="session")
def flat() -> Terrain:
    t = Terrain(seed=1)
    t.heights = np.zeros_like(t.heights)
    t.vertices, t.triangles = heightfield_mesh(t.heights)
    t.drive = KinematicDrive(DEFAULT_SPEC, t.vertices, t.triangles, seed=1)
    return t
