"""Voxel states and the arrays a :class:`~server.autonomy.terrain_map.TerrainMap` is made of.

They live apart from ``terrain_map`` so that the code TerrainMap itself uses (its files, its
DEM constructor) can produce a map's arrays without importing TerrainMap: no import cycle.
"""

from __future__ import annotations

from typing import Any, TypedDict

import numpy as np

UNOBSERVED, FREE, OCCUPIED = 0, 1, 2
"""Voxel states stored in ``TerrainMap.state`` (uint8)."""


class MapFields(TypedDict):
    """The keyword arguments of ``TerrainMap`` (frames and units: see its docstring)."""

    resolution_m: float
    origin: np.ndarray
    sdf: np.ndarray
    state: np.ndarray
    truncation_m: float
    surface_points: np.ndarray
    surface_normals: np.ndarray
    metadata: dict[str, Any]
