"""The mission model's choices as ``Literal`` types, for schemas that validate them (pydantic).

Each is built from the one tuple of choices (``PLANNERS``, ``MODES``, ...), so a schema field
typed ``PlannerName`` accepts exactly the model's planners and lists them in its JSON
schema. Type checkers see the base types (a ``Literal`` needs literal values to them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from server.mission.config import LOCALIZERS, MAP_KINDS
from server.mission.plan_options import MODE_COSTS, MODES, PLAN_BUDGETS, PLANNERS, SINGLE_MODES

__all__ = ["LocalizerName", "MapKind", "ModeCost", "Modes", "PlanBudget", "PlannerName", "SingleMode"]

if TYPE_CHECKING:
    PlannerName = str
    Modes = int
    SingleMode = str
    PlanBudget = str
    MapKind = str
    LocalizerName = str
    ModeCost = str
else:
    PlannerName = Literal[PLANNERS]
    Modes = Literal[MODES]
    SingleMode = Literal[SINGLE_MODES]
    PlanBudget = Literal[PLAN_BUDGETS]
    MapKind = Literal[MAP_KINDS]
    LocalizerName = Literal[LOCALIZERS]
    ModeCost = Literal[MODE_COSTS]
