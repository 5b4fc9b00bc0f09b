"""LiDAR localization (paper II-B): odometry, pose graph, local map, global registration.

Libraries (chosen by measurement, docs/benchmarks.md): small_gicp for GICP/VGICP
registration, GTSAM iSAM2 for the pose graph, the mapping package's ray integrator for the
local TerrainMap.
"""

from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.global_registration import GlobalFix, GlobalRegistrar
from server.autonomy.localization.odometry import OdometryStep, ScanOdometry, scan_to_rover
from server.autonomy.localization.pose_graph import PoseGraph
from server.autonomy.localization.slam import SlamLocalizer
from server.autonomy.localization.state import Localizer, LocalizerHealth, LocalizerState
from server.autonomy.localization.truth import TruthLocalizer

__all__ = [
    "GlobalFix",
    "GlobalRegistrar",
    "Localizer",
    "LocalizerHealth",
    "LocalizerState",
    "OdometryStep",
    "PoseGraph",
    "ScanOdometry",
    "SlamConfig",
    "SlamLocalizer",
    "TruthLocalizer",
    "scan_to_rover",
]
