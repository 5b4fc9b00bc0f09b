"""Campaign specs: which sites, configurations and how many trials (paper IV, Table I).

A spec is YAML or JSON validated by pydantic. It names sites (a generated site id, its size and
optional fixed goal sets), and cells: one configuration (map global/local, single/multiple
goals, one or two mobility modes, recovery on/off) on one site, run ``trials`` times. Every
trial of a cell is an independent mission with its own seed (see ``server.campaign.trials``).

Example (YAML)::

    name: my-campaign
    seed: 7
    seeds: evaluation
    defaults: {localizer: slam, plan_time_s: 5, max_sim_s: 600, wall_timeout_s: 900}
    sites:
      - {name: s1, site_id: 1, size_m: 30}
    cells:
      - {site: s1, map: global, goals: single, modes: 1, trials: 3}
      - {site: s1, map: local, goals: single, modes: 1, recovery: [true, false], trials: 2}

Lengths are metres, times seconds (``max_sim_s`` simulated, ``wall_timeout_s`` wall clock).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from server.autonomy.errors import InvalidCampaignSpec
from server.autonomy.seeds import SeedKind
from server.mission.choice_types import (
    LocalizerName,
    MapKind,
    ModeCost,
    Modes,
    PlanBudget,
    PlannerName,
    SingleMode,
)
from server.mission.config import MissionConfig

GoalCount = Literal["single", "multi"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TrialDefaults(_Strict):
    """Mission settings shared by every cell unless the cell overrides them.

    Attributes:
        size_m: Side of the generated square site (m), 5..100.
        localizer: "slam" (LiDAR SLAM) or "truth" (simulator ground truth).
        planner: OMPL planner name (abitstar default).
        plan_time_s: Planner budget per plan (s), counted as ``plan_budget`` says.
        plan_budget: "motions" (deterministic) or "time" (wall clock), as in a mission.
        max_sim_s: Simulated-time limit of one trial (s); the mission fails past it.
        wall_timeout_s: Wall-clock limit of one trial (s); the trial process is killed past it
            and recorded as an error.
        recovery: Snag/stuck recovery on (True) or off.
    """

    size_m: float = Field(MissionConfig.size_m, ge=5.0, le=100.0)
    localizer: LocalizerName = MissionConfig.localizer
    planner: PlannerName = MissionConfig.planner
    plan_time_s: float = Field(MissionConfig.plan_time_s, gt=0.0, le=600.0)
    plan_budget: PlanBudget = MissionConfig.plan_budget
    max_sim_s: float = Field(MissionConfig.max_sim_s, gt=0.0)
    wall_timeout_s: float = Field(1800.0, gt=0.0)
    recovery: bool = MissionConfig.recovery


class SiteSpec(_Strict):
    """One terrain site.

    Attributes:
        name: Key the cells use.
        site_id: Generator id: 1 benign, 2 rough, 3 ridges and overhangs.
        size_m: Site side (m); None = the defaults' size_m.
        goal_sets: Optional fixed goal sets, each a list of (x, y) in G (m). Trial k of a cell
            uses goal set k mod len(goal_sets); a "single" cell uses the set's first goal.
            None = the site's suggested goals.
        leg_m: Optional [min, max] straight-line leg length (m) of goals drawn for each
            trial from its site's drivable ground (from the site's start; see
            ``server.sim.sites.goals``). None = the site's suggested goals (legs of
            10-25 m). Not with ``goal_sets``.
    """

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    site_id: int = Field(ge=1, le=3)
    size_m: float | None = Field(None, ge=5.0, le=100.0)
    goal_sets: list[list[tuple[float, float]]] | None = None
    leg_m: tuple[float, float] | None = None

    @field_validator("leg_m")
    @classmethod
    def _leg_range(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and not (1.0 <= v[0] <= v[1] <= 100.0):
            raise ValueError(
                f"leg_m must be [min, max] with 1 <= min <= max <= 100 (m), got {list(v)}")
        return v

    @model_validator(mode="after")
    def _one_goal_source(self) -> SiteSpec:
        if self.leg_m is not None and self.goal_sets is not None:
            raise ValueError("give goal_sets or leg_m, not both (leg_m draws goals; "
                             "goal_sets fixes them)")
        return self

    @field_validator("goal_sets")
    @classmethod
    def _non_empty_sets(
        cls, v: list[list[tuple[float, float]]] | None
    ) -> list[list[tuple[float, float]]] | None:
        if v is not None:
            if not v:
                raise ValueError("goal_sets is empty: give at least one set or leave it out")
            for i, goals in enumerate(v):
                if not goals:
                    raise ValueError(f"goal set {i} is empty: give at least one (x, y) goal")
        return v


CELL_MODES = 1
"""The one campaign default apart from the mission model's (``MissionConfig.modes`` is 2): a
cell is a Table I column, and a cell that names no ``modes`` is the paper's single-mode
configuration (the built-in specs name it anyway)."""


class CellSpec(_Strict):
    """One configuration on one site, run ``trials`` times.

    ``recovery`` may be a list ([true, false]) to run the cell once per value; None = the
    defaults' recovery. The per-mission overrides (plan_time_s, max_sim_s, ...) are optional.
    ``name`` is only needed to tell apart two cells with the same site and configuration.
    ``single_mode`` is the mode of a ``modes: 1`` cell: "active" (active suspension
    throughout, as the paper's single-mode trials drove; the default) or "passive" (locked
    limbs only). ``mode_cost`` is how the planner weighs a metre in each mode: "fixed" (the
    active-suspension factor; the default) or "learned" (``server.mission.mode_costs``).
    """

    site: str
    name: str | None = Field(None, pattern=r"^[A-Za-z0-9_.-]+$")
    map: MapKind = MissionConfig.map_kind
    goals: GoalCount = "single"
    modes: Modes = CELL_MODES
    single_mode: SingleMode = MissionConfig.single_mode
    mode_cost: ModeCost = MissionConfig.mode_cost
    recovery: bool | list[bool] | None = None
    trials: int = Field(ge=0, le=10_000)
    localizer: LocalizerName | None = None
    planner: PlannerName | None = None
    plan_time_s: float | None = Field(None, gt=0.0, le=600.0)
    max_sim_s: float | None = Field(None, gt=0.0)
    wall_timeout_s: float | None = Field(None, gt=0.0)

    @field_validator("recovery")
    @classmethod
    def _recovery_values(cls, v: bool | list[bool] | None) -> bool | list[bool] | None:
        if isinstance(v, list) and (not v or len(set(v)) != len(v)):
            raise ValueError("recovery list must be non-empty without repeats, e.g. [true, false]")
        return v


class CampaignSpec(_Strict):
    """A whole campaign: sites, cells and the seed stream every trial seed derives from.

    ``seed`` numbers the campaign's seed stream and ``seeds`` picks the protocol's kind
    (``server.autonomy.seeds``): "evaluation" (the default; a campaign reports numbers) or
    "tuning" (a campaign to develop against). Trial seeds follow the protocol's written
    rule (``server.campaign.trials.trial_seed``); none is picked by hand.
    """

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    seed: int = Field(0, ge=0, lt=2**32)
    seeds: SeedKind = "evaluation"
    description: str = ""
    defaults: TrialDefaults = Field(default_factory=lambda: TrialDefaults.model_validate({}))
    sites: list[SiteSpec] = Field(min_length=1)
    cells: list[CellSpec] = Field(min_length=1)

    @model_validator(mode="after")
    def _cross_check(self) -> CampaignSpec:
        names = [s.name for s in self.sites]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"site names must be unique; repeated: {dupes}")
        from server.sim.sites.missions import MAP_MARGIN_M  # heavy: only when validating

        for i, s in enumerate(self.sites):
            size = s.size_m if s.size_m is not None else self.defaults.size_m
            longest = (size - 2.0 * MAP_MARGIN_M) * math.sqrt(2.0)
            if s.leg_m is not None and s.leg_m[0] > longest:
                raise ValueError(
                    f"sites[{i}] ({s.name!r}): leg_m {list(s.leg_m)} cannot be drawn on a "
                    f"{size:g} m site, whose goals lie {MAP_MARGIN_M:g} m inside the edge (the "
                    f"longest leg there is {longest:.1f} m); lower leg_m or raise size_m")
        by_name = {s.name: s for s in self.sites}
        for i, cell in enumerate(self.cells):
            site = by_name.get(cell.site)
            if site is None:
                raise ValueError(f"cells[{i}] names site {cell.site!r}, not among {names}")
            if cell.goals == "multi" and site.goal_sets is not None:
                short = [j for j, g in enumerate(site.goal_sets) if len(g) < 2]
                if short:
                    raise ValueError(
                        f"cells[{i}] is a multi-goal cell but site {site.name!r} goal sets "
                        f"{short} have fewer than 2 goals"
                    )
        if sum(c.trials for c in self.cells) == 0:
            raise ValueError("the campaign has no trials: give some cell trials >= 1")
        return self

    def site(self, name: str) -> SiteSpec:
        """The site called ``name`` (validated to exist for every cell)."""
        for s in self.sites:
            if s.name == name:
                return s
        raise InvalidCampaignSpec(f"no site {name!r} in campaign {self.name!r}")

    def scaled(self, factor: float) -> CampaignSpec:
        """The same campaign with every non-empty cell's trials scaled by ``factor``.

        Each cell keeps at least one trial; counts are rounded to the nearest integer.
        """
        if not factor > 0.0:
            raise InvalidCampaignSpec(f"--trials-scale must be > 0, got {factor}")
        cells = [
            c.model_copy(update={"trials": max(1, round(c.trials * factor)) if c.trials else 0})
            for c in self.cells
        ]
        return self.model_copy(update={"cells": cells})


def _format_validation(exc: ValidationError, source: str) -> str:
    lines = [f"invalid campaign spec {source}:"]
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
        lines.append(f"  {loc}: {err['msg']}")
    return "\n".join(lines)


def parse_spec(data: object, source: str = "<data>") -> CampaignSpec:
    """Validate a decoded spec (dict); raises InvalidCampaignSpec with every problem listed."""
    if not isinstance(data, dict):
        raise InvalidCampaignSpec(
            f"campaign spec {source} must be a mapping at the top level, got {type(data).__name__}"
        )
    try:
        return CampaignSpec.model_validate(data)
    except ValidationError as exc:
        raise InvalidCampaignSpec(_format_validation(exc, source)) from None
