"""The europa-nav engine: maps, settling, planning, tracking, control, metrics.

Imports numpy, scipy, open3d and ompl only; never fastapi, viser or pybullet.
"""

from server.autonomy.energy import EnergyMeter
from server.autonomy.errors import (
    CampaignStoreMismatch,
    EuropaNavError,
    GoalNotTraversable,
    InvalidCampaignSpec,
    InvalidInput,
    MapBuildError,
    OutsideMap,
    PlanningFailed,
)
from server.autonomy.failure_monitor import FailureEvent, FailureKind, FailureMonitor, MonitorConfig
from server.autonomy.limb_kinematics import LimbLookupTable
from server.autonomy.localization.state import Localizer, LocalizerHealth, LocalizerState
from server.autonomy.localization.truth import TruthLocalizer
from server.autonomy.metrics import TrialMetrics, compute_trial_metrics
from server.autonomy.mobility import ControllerConfig, MobilityController
from server.autonomy.mode_policy import SINGLE_MODES, ModePolicy
from server.autonomy.navigator import Navigator, NavigatorParams, NavTick
from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.recovery import KeepOut, RecoveryParams, apply_keep_outs
from server.autonomy.rover_io import (
    JOINT_NAMES,
    GroundTruth,
    JointCommand,
    LidarScan,
    RoverIO,
    SensorFrame,
)
from server.autonomy.rover_spec import DEFAULT_SPEC, MotorSpec, RoverSpec
from server.autonomy.terrain_map import FREE, OCCUPIED, UNOBSERVED, Elevation, TerrainMap
from server.autonomy.tracker import PathTracker, TrackerCommand, TrackerParams, TrackerState
from server.autonomy.transforms import Pose

__all__ = [
    "Localizer",
    "LocalizerHealth",
    "LocalizerState",
    "TruthLocalizer",
    "ControllerConfig",
    "EnergyMeter",
    "FailureEvent",
    "FailureKind",
    "FailureMonitor",
    "LimbLookupTable",
    "ModePolicy",
    "SINGLE_MODES",
    "MobilityController",
    "MonitorConfig",
    "KeepOut",
    "NavTick",
    "Navigator",
    "NavigatorParams",
    "PathTracker",
    "RecoveryParams",
    "TrackerCommand",
    "TrackerParams",
    "TrackerState",
    "TrialMetrics",
    "apply_keep_outs",
    "compute_trial_metrics",
    "DEFAULT_SPEC",
    "FREE",
    "OCCUPIED",
    "UNOBSERVED",
    "Elevation",
    "TerrainMap",
    "CampaignStoreMismatch",
    "JOINT_NAMES",
    "EuropaNavError",
    "GoalNotTraversable",
    "GroundTruth",
    "InvalidCampaignSpec",
    "InvalidInput",
    "JointCommand",
    "LidarScan",
    "MapBuildError",
    "Mode",
    "MotorSpec",
    "OutsideMap",
    "PathPose",
    "PlannedPath",
    "PlanningFailed",
    "Pose",
    "RoverIO",
    "RoverSpec",
    "SensorFrame",
]
