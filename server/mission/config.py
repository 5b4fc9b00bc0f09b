"""The mission config: a site, goals and the autonomy options, with their choices.

:func:`server.mission.run_mission` consumes a :class:`MissionConfig`; the API's
MissionManager, the CLI and the campaign runner build one. Frames: goals are (x, y) in the
world frame G (z up); units SI.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server.autonomy.errors import InvalidInput
from server.mission.plan_options import (
    MOTIONS_PER_PLAN_S,
    PLAN_BUDGETS,
    PLAN_TIME_CAP_FACTOR,
    PLANNERS,
    PlanOptions,
)

MAP_KINDS = ("global", "local")
LOCALIZERS = ("slam", "truth")

__all__ = ["LOCALIZERS", "MAP_KINDS", "MOTIONS_PER_PLAN_S", "PLANNERS", "PLAN_BUDGETS",
           "PLAN_TIME_CAP_FACTOR", "MissionConfig", "PlanOptions"]


@dataclass
class MissionConfig:
    """One mission: a site, goals and the autonomy options (paper Table I columns).

    Attributes:
        site_id: 1 benign, 2 rough, 3 ridges.
        seed: Seed of the site, the simulator noise and the planner (same seed, same run).
        size_m: Side of the square site (m).
        goals: Goals (x, y) in G (m), visited in order; None uses the site's suggested goals.
        modes: 1 (one mode, ``single_mode``) or 2 (the planner picks the mode per pose).
        single_mode: The mode of a ``modes=1`` mission: "active" (active suspension
            throughout, the paper's single-mode trials; the default) or "passive" (locked
            limbs only; ground that needs active suspension is not traversable).
        map_kind: "global" plans on the prior site map; "local" only on the SLAM local map.
        localizer: "slam" (LiDAR SLAM) or "truth" (simulator ground truth).
        recovery: Back away, mark a keep-out and replan on a snag (paper V future work).
        planner: OMPL planner name (abitstar default).
        plan_time_s: Planner budget per plan (s). With ``plan_budget`` "motions" (the
            default) it is counted in motion checks, ``MOTIONS_PER_PLAN_S`` per second (what
            ABIT* checks per second on the 2-core reference machine), with a wall-clock cap
            of ``PLAN_TIME_CAP_FACTOR`` times it; "time" stops at plan_time_s of wall clock.
        plan_budget: "motions" (same seed, same run on any machine) or "time".
        max_sim_s: Simulated-time limit of the mission (s); past it the mission fails.
        out_dir: Where the MCAP log and the JSON summary go (None: nowhere); the CLI
            adds the figures.
        plan_stop_at_first: End each plan at the planner's first solution. False uses
            the whole budget (better paths).
        operator_interventions: At a failure an operator could clear, simulate the field
            team's intervention and go on (``server.mission.intervention``; the paper's
            semantics, used with ``recovery`` off), instead of ending the mission.
        mode_cost: "fixed" or "learned" (``PlanOptions.mode_cost``); "learned" reads the
            model file of ``server.mission.mode_costs`` (checked by ``validate``).
        plan_id: The operator's approved plan the mission executes (its stored id), or
            None: the mission plans its first leg itself. The plan's path is handed to
            ``run_mission`` as ``approved_plan``.
    """

    site_id: int
    seed: int = 0
    size_m: float = 40.0
    goals: list[tuple[float, float]] | None = None
    modes: int = PlanOptions.modes
    single_mode: str = PlanOptions.single_mode
    map_kind: str = "global"
    localizer: str = "slam"
    recovery: bool = True
    planner: str = PlanOptions.planner
    plan_time_s: float = PlanOptions.plan_time_s
    max_sim_s: float = 1200.0
    out_dir: Path | None = None
    plan_stop_at_first: bool = PlanOptions.stop_at_first
    plan_budget: str = PlanOptions.plan_budget
    operator_interventions: bool = False
    plan_id: int | None = None
    mode_cost: str = PlanOptions.mode_cost

    def plan_options(self) -> PlanOptions:
        """The options every plan of this mission is made with."""
        return PlanOptions(planner=self.planner, plan_time_s=self.plan_time_s,
                           plan_budget=self.plan_budget, modes=self.modes,
                           single_mode=self.single_mode, stop_at_first=self.plan_stop_at_first,
                           mode_cost=self.mode_cost)

    def validate(self) -> None:
        """Raise InvalidInput naming the bad field and its allowed values."""
        self.plan_options().validate()
        if self.map_kind not in MAP_KINDS:
            raise InvalidInput(f"map_kind must be one of {MAP_KINDS}, got {self.map_kind!r}")
        if self.localizer not in LOCALIZERS:
            raise InvalidInput(f"localizer must be one of {LOCALIZERS}, got {self.localizer!r}")
        if not self.max_sim_s > 0:
            raise InvalidInput(f"max_sim_s must be > 0 s, got {self.max_sim_s}")
        if self.goals is not None:
            if len(self.goals) == 0:
                raise InvalidInput("goals is empty: give at least one (x, y) or None")
            for g in self.goals:
                if len(g) != 2 or not all(abs(float(v)) < 1e6 for v in g):
                    raise InvalidInput(f"each goal must be a finite (x, y) in metres, got {g}")
                if not (0.0 <= g[0] <= self.size_m and 0.0 <= g[1] <= self.size_m):
                    raise InvalidInput(
                        f"goal {g} lies outside the site [0, {self.size_m}] m square"
                    )

    def to_dict(self) -> dict[str, Any]:
        return {
            "site_id": self.site_id, "seed": self.seed, "size_m": self.size_m,
            "goals": None if self.goals is None else [list(g) for g in self.goals],
            "modes": self.modes, "single_mode": self.single_mode, "map_kind": self.map_kind, "localizer": self.localizer,
            "recovery": self.recovery, "planner": self.planner,
            "plan_time_s": self.plan_time_s, "max_sim_s": self.max_sim_s,
            "out_dir": None if self.out_dir is None else str(self.out_dir),
            "plan_stop_at_first": self.plan_stop_at_first, "plan_budget": self.plan_budget,
            "operator_interventions": self.operator_interventions,
            "plan_id": self.plan_id, "mode_cost": self.mode_cost,
        }
