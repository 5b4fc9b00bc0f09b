"""One mission model, apart from the simulator: config, plan policy, loop and messages.

Written against the engine's ``RoverIO``, ``Localizer`` and a plan function; the world
(simulated or real rover, terrain, truth) comes from a :data:`WorldFactory` the caller
passes (``server.sim.mission_world.open_sim_world`` for the simulator). This package
imports no simulator, FastAPI or viser. Public names load lazily, so the API can read the
config's defaults without loading the Navigator.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "LOCALIZERS": "server.mission.config",
    "MAP_KINDS": "server.mission.config",
    "MOTIONS_PER_PLAN_S": "server.mission.config",
    "PLAN_BUDGETS": "server.mission.config",
    "PLAN_TIME_CAP_FACTOR": "server.mission.config",
    "MissionConfig": "server.mission.config",
    "MissionControl": "server.mission.control",
    "run_mission": "server.mission.loop",
    "METRIC_KEYS": "server.mission.messages",
    "MissionResult": "server.mission.messages",
    "MissionStatus": "server.mission.messages",
    "Telemetry": "server.mission.messages",
    "make_plan_fn": "server.mission.plan_fn",
    "MissionWorld": "server.mission.world",
    "WorldFactory": "server.mission.world",
    "WorldRequest": "server.mission.world",
}

__all__ = [
    "LOCALIZERS",
    "MAP_KINDS",
    "METRIC_KEYS",
    "MOTIONS_PER_PLAN_S",
    "MissionConfig",
    "MissionControl",
    "MissionResult",
    "MissionStatus",
    "MissionWorld",
    "PLAN_BUDGETS",
    "PLAN_TIME_CAP_FACTOR",
    "Telemetry",
    "WorldFactory",
    "WorldRequest",
    "make_plan_fn",
    "run_mission",
]

if TYPE_CHECKING:
    from server.mission.config import (
        LOCALIZERS,
        MAP_KINDS,
        MOTIONS_PER_PLAN_S,
        PLAN_BUDGETS,
        PLAN_TIME_CAP_FACTOR,
        MissionConfig,
    )
    from server.mission.control import MissionControl
    from server.mission.loop import run_mission
    from server.mission.messages import METRIC_KEYS, MissionResult, MissionStatus, Telemetry
    from server.mission.plan_fn import make_plan_fn
    from server.mission.world import MissionWorld, WorldFactory, WorldRequest


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
