"""Map builders: survey rays or user point clouds -> TerrainMap (see terrain_map.py).

Public names are loaded lazily so that ``server.autonomy.terrain_map`` can import helpers
from this package without an import cycle.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "VoxelIntegrator": "server.autonomy.mapping.integrator",
    "build_map_from_rays": "server.autonomy.mapping.integrator",
    "build_map_from_cloud": "server.autonomy.mapping.cloud",
    "load_point_cloud": "server.autonomy.mapping.cloud",
    "signed_distance": "server.autonomy.mapping.esdf",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
