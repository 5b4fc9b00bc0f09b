"""LiDAR localization (paper II-B): odometry, pose graph, local map, global registration.

Libraries (chosen by measurement, docs/benchmarks.md): small_gicp for GICP/VGICP
registration, open3d's pose graph (GTSAM segfaults next to ompl here), the mapping
package's ray integrator for the local TerrainMap. Public names load lazily, so importing
the protocol types does not load small_gicp.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "GlobalFix": "server.autonomy.localization.global_registration",
    "GlobalRegistrar": "server.autonomy.localization.global_registration",
    "Localizer": "server.autonomy.localization.state",
    "LocalizerHealth": "server.autonomy.localization.state",
    "LocalizerState": "server.autonomy.localization.state",
    "OdometryStep": "server.autonomy.localization.odometry",
    "PoseGraph": "server.autonomy.localization.pose_graph",
    "ScanOdometry": "server.autonomy.localization.odometry",
    "SlamConfig": "server.autonomy.localization.config",
    "SlamLocalizer": "server.autonomy.localization.slam",
    "TruthLocalizer": "server.autonomy.localization.truth",
    "scan_to_rover": "server.autonomy.localization.odometry",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
