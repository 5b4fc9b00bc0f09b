"""Run one mission in the simulator: site, map, rover, localizer, navigator, metrics, log.

The types (MissionConfig, MissionControl, Telemetry, MissionResult) live in
``server.sim.mission_types`` and are re-exported here; ``run_mission`` is added here as
the simulator, localizer and planner parts land.
"""

from __future__ import annotations

from server.sim.mission_types import (
    METRIC_KEYS,
    MissionConfig,
    MissionControl,
    MissionResult,
    MissionStatus,
    Telemetry,
)

__all__ = [
    "METRIC_KEYS",
    "MissionConfig",
    "MissionControl",
    "MissionResult",
    "MissionStatus",
    "Telemetry",
]
