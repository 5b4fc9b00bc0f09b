"""How a plan is made: the options a plan request and a mission share, and the budget rule.

One :class:`PlanOptions` holds each planning default once; ``MissionConfig``, the API's
schemas, the CLI options, the console's widgets and the campaign specs take their defaults
and choices from here (``tests/mission/test_surfaces.py`` walks them). A plan budget means
the same everywhere (Plan, Execute, ``rover plan``, ``rover mission run``, campaigns):
:func:`planner_budget` turns ``plan_time_s`` and ``plan_budget`` into the Planner's
``time_s`` and ``max_motions``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from server.autonomy.errors import InvalidInput
from server.autonomy.mode_policy import (
    DEFAULT_MODES,
    DEFAULT_SINGLE_MODE,
    MODE_COUNTS,
    SINGLE_MODES,
)
from server.autonomy.planner_names import DEFAULT_PLANNER, PLANNER_NAMES
from server.mission.mode_costs import learned_mode_costs

PLANNERS = PLANNER_NAMES
"""Planner names (OMPL), ``DEFAULT_PLANNER`` first."""
MODES = MODE_COUNTS
MODE_COSTS = ("fixed", "learned")
"""How the planner weighs a metre in each mode: "fixed" (the paper's factor,
``RoverSpec.active_suspension_cost_weight`` for active suspension, 1 for locked limbs) or
"learned" (energy per metre by mode and terrain class, ``server.mission.mode_costs``)."""
PLAN_BUDGETS = ("motions", "time")
"""How ``plan_time_s`` is counted: in motion checks (``MOTIONS_PER_PLAN_S`` per second:
the same seed plans the same path on any machine) or in wall-clock seconds."""
MOTIONS_PER_PLAN_S = 200
"""Motion checks per second of planning budget (``plan_budget`` "motions"): ABIT* checked
793-1,038 motions in 5 s on site-2 and site-3 queries it did not solve, on the idle 2-core
reference machine (docs/benchmarks.md)."""
PLAN_TIME_CAP_FACTOR = 10.0
"""With a motion budget, a plan still stops after this many times plan_time_s of wall clock
(a very loaded machine); only then does the run depend on machine speed."""

__all__ = ["DEFAULT_PLANNER", "DEFAULT_SINGLE_MODE", "MODES", "MODE_COSTS", "MOTIONS_PER_PLAN_S",
           "PLANNERS", "PLAN_BUDGETS", "PLAN_TIME_CAP_FACTOR", "SINGLE_MODES", "PlanOptions",
           "planner_budget"]


def planner_budget(plan_time_s: float, plan_budget: str) -> tuple[float, int | None]:
    """(time_s, max_motions) of ``Planner.plan`` for a budget of ``plan_time_s`` per leg.

    "motions": ``MOTIONS_PER_PLAN_S`` motion checks per second, with a wall-clock cap of
    ``PLAN_TIME_CAP_FACTOR`` times the budget; "time": ``plan_time_s`` of wall clock.
    """
    if plan_budget not in PLAN_BUDGETS:
        raise InvalidInput(f"plan_budget must be one of {PLAN_BUDGETS}, got {plan_budget!r}")
    if plan_budget == "motions":
        return plan_time_s * PLAN_TIME_CAP_FACTOR, max(1, round(plan_time_s * MOTIONS_PER_PLAN_S))
    return plan_time_s, None


@dataclass(frozen=True)
class PlanOptions:
    """The options of one plan (the operator's Plan, and every plan a mission makes).

    Attributes:
        planner: OMPL planner name, one of ``PLANNERS``.
        plan_time_s: Budget per leg (s), counted as ``plan_budget`` says. 5 s of motion
            checks (1,000) finds the first solution of a 15-25 m global-map leg in a median
            0.1 s; the budget only runs out on hard legs.
        plan_budget: "motions" (deterministic; the default) or "time" (wall clock).
        modes: 1 (one mode, ``single_mode``) or 2 (the planner picks the mode per pose).
        single_mode: The mode of a ``modes=1`` plan: "active" (active suspension throughout,
            the paper's single-mode trials) or "passive" (locked limbs only).
        stop_at_first: End each leg at its first solution (the operator sees a plan fast);
            False spends the whole budget improving it.
        mode_cost: "fixed" (active suspension costs the spec's fixed factor) or "learned"
            (the learned mode-cost model, ``server.mission.mode_costs``), one of ``MODE_COSTS``.
    """

    planner: str = DEFAULT_PLANNER
    plan_time_s: float = 5.0
    plan_budget: str = "motions"
    modes: int = DEFAULT_MODES
    single_mode: str = DEFAULT_SINGLE_MODE
    stop_at_first: bool = True
    mode_cost: str = "fixed"

    def validate(self) -> None:
        """Raise InvalidInput naming the bad field and its allowed values (with "learned"
        mode costs, ``ModeCostModelError`` when the model file is missing or bad)."""
        if self.planner not in PLANNERS:
            raise InvalidInput(f"planner must be one of {PLANNERS}, got {self.planner!r}")
        if self.modes not in MODES:
            raise InvalidInput(f"modes must be 1 or 2, got {self.modes}")
        if self.single_mode not in SINGLE_MODES:
            raise InvalidInput(
                f"single_mode must be one of {SINGLE_MODES} (the mode of a modes=1 mission), "
                f"got {self.single_mode!r}")
        if self.plan_budget not in PLAN_BUDGETS:
            raise InvalidInput(f"plan_budget must be one of {PLAN_BUDGETS}, got {self.plan_budget!r}")
        if self.mode_cost not in MODE_COSTS:
            raise InvalidInput(f"mode_cost must be one of {MODE_COSTS}, got {self.mode_cost!r}")
        if self.mode_cost == "learned":
            learned_mode_costs()  # ModeCostModelError now (a bad file), not at the first plan
        if not self.plan_time_s > 0:
            raise InvalidInput(f"plan_time_s must be > 0 s, got {self.plan_time_s}")

    def budget(self) -> tuple[float, int | None]:
        """(time_s, max_motions) of ``Planner.plan`` (see :func:`planner_budget`)."""
        return planner_budget(self.plan_time_s, self.plan_budget)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def differences(self, other: PlanOptions) -> list[str]:
        """'name: this -> other' for each option that differs (empty when equal)."""
        a, b = self.to_dict(), other.to_dict()
        return [f"{k}: {a[k]!r} -> {b[k]!r}" for k in a if a[k] != b[k]]
