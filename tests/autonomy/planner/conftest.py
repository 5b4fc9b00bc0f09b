"""Shared small maps for planner tests (built once per session)."""

from __future__ import annotations

import pytest

from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.planner.maps import RES, bumpy_heights


@pytest.fixture(scope="session")
def bumpy_map() -> TerrainMap:
    """10 m x 10 m with 25 smooth mounds: two-mode paths wind between and over them."""
    return TerrainMap.from_heightfield(bumpy_heights(10.0, seed=4, count=25, smooth=True), RES)


@pytest.fixture(scope="session")
def mild_map() -> TerrainMap:
    """10 m x 10 m with 10 mounds: passive-only corridors exist."""
    return TerrainMap.from_heightfield(bumpy_heights(10.0, seed=5, count=10, smooth=True), RES)
