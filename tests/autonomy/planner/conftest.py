"""Shared small maps for planner tests (built once per session)."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.terrain_map import TerrainMap

RES = 0.05


def bumpy_heights(size_m: float, seed: int, count: int) -> np.ndarray:
    """Flat ground with ``count`` rounded salt mounds 0.15-0.9 m high."""
    n = int(round(size_m / RES)) + 1
    rng = np.random.default_rng(seed)
    x = np.arange(n) * RES
    xx, yy = np.meshgrid(x, x, indexing="ij")
    h = np.zeros((n, n))
    for _ in range(count):
        cx, cy = rng.uniform(1.5, size_m - 1.5, 2)
        r, top = rng.uniform(0.3, 0.8), rng.uniform(0.15, 0.9)
        h = np.maximum(h, top * np.sqrt(np.clip(1 - ((xx - cx) ** 2 + (yy - cy) ** 2) / r**2, 0, None)))
    return h


@pytest.fixture(scope="session")
def bumpy_map() -> TerrainMap:
    """10 m x 10 m with 25 mounds."""
    return TerrainMap.from_heightfield(bumpy_heights(10.0, seed=4, count=25), RES)


@pytest.fixture(scope="session")
def mild_map() -> TerrainMap:
    """10 m x 10 m with 10 mounds: passive-only corridors exist."""
    return TerrainMap.from_heightfield(bumpy_heights(10.0, seed=5, count=10), RES)
