"""Expanding a campaign spec into trials, each with its own deterministic seed.

A trial's seed follows the seed protocol (``server.autonomy.seeds``): seed k of the stream
``campaign/<campaign seed>/<site name>`` of the spec's kind (evaluation by default, tuning
on request), where k is the replicate index. Trial k of every cell on one site therefore shares its seed
(common random numbers): the global- and local-map cells, one- and two-mode cells and the
recovery on/off cells see the same seeded site and noise, so their differences come from the
configuration, not from the draw. Adding or scaling cells never changes an existing trial's seed.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from typing import Any

from server.autonomy.errors import InvalidCampaignSpec
from server.autonomy.seeds import SeedKind, protocol_seed
from server.campaign.spec import CampaignSpec, CellSpec, GoalCount, MapKind
from server.mission.config import MissionConfig


@dataclass(frozen=True)
class TrialConfig:
    """One trial: a MissionConfig's fields plus the trial's identity in the campaign.

    Attributes:
        trial_id: "<cell>/<k>", unique in the campaign and stable across reruns.
        cell: Cell key, e.g. "site1.global.single.m1.rec".
        replicate: k, the trial's index within its cell.
        seed: Mission seed (uint32) derived from the campaign seed, site and k.
        site_name, site_id, size_m: The site (size in m).
        goals: Explicit goals [(x, y) in G, m], or None for the site's suggested goals.
        goal_count: "single" (the first goal only) or "multi" (several goals in order;
            with suggested goals, the first ``mission_trial.MULTI_GOALS``).
        modes, map_kind, localizer, recovery, planner, plan_time_s, max_sim_s: As MissionConfig.
        single_mode: As MissionConfig (the mode of a ``modes=1`` trial).
        plan_budget: As MissionConfig (how plan_time_s is counted; the defaults' plan_budget).
        leg_m: With ``goals`` None: [min, max] leg length (m) of goals drawn from the site's
            drivable ground (``mission_trial.resolve_goals``); None = the suggested goals.
        wall_timeout_s: Wall-clock limit (s) after which the runner kills the trial.
        mode_cost: As MissionConfig ("fixed" or "learned" mode costs).
    """

    trial_id: str
    cell: str
    replicate: int
    seed: int
    site_name: str
    site_id: int
    size_m: float
    goals: tuple[tuple[float, float], ...] | None
    goal_count: GoalCount
    modes: int
    map_kind: MapKind
    localizer: str
    recovery: bool
    planner: str
    plan_time_s: float
    max_sim_s: float
    wall_timeout_s: float
    single_mode: str = MissionConfig.single_mode
    leg_m: tuple[float, float] | None = None
    plan_budget: str = MissionConfig.plan_budget
    mode_cost: str = MissionConfig.mode_cost

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (goals as lists)."""
        d = asdict(self)
        d["goals"] = None if self.goals is None else [list(g) for g in self.goals]
        d["leg_m"] = None if self.leg_m is None else list(self.leg_m)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrialConfig:
        goals, leg = d.get("goals"), d.get("leg_m")
        return cls(**{**d, "goals": None if goals is None else tuple(tuple(g) for g in goals),
                      "leg_m": None if leg is None else tuple(leg)})

    def fingerprint(self) -> str:
        """Hash of everything that decides the trial's outcome (used to detect stale stores)."""
        d = self.to_dict()
        d.pop("wall_timeout_s")
        if d["leg_m"] is None:  # stores written before leg_m existed stay valid
            d.pop("leg_m")
        if d["plan_budget"] == "motions":  # ... and before plan_budget was a trial field
            d.pop("plan_budget")
        if d["mode_cost"] == "fixed":  # ... and before mode_cost was
            d.pop("mode_cost")
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def seed_stream(campaign_seed: int, site_name: str) -> str:
    """The protocol stream of a campaign's trials on one site: ``campaign/<seed>/<site>``."""
    return f"campaign/{int(campaign_seed)}/{site_name}"


def trial_seed(campaign_seed: int, site_name: str, replicate: int,
               kind: SeedKind = "evaluation") -> int:
    """Mission seed for trial ``replicate`` on ``site_name`` (uint32, deterministic):
    seed ``replicate`` of ``seed_stream(campaign_seed, site_name)`` of ``kind``."""
    if replicate < 0:
        raise InvalidCampaignSpec(f"replicate index must be >= 0, got {replicate}")
    return protocol_seed(kind, seed_stream(campaign_seed, site_name), replicate)


def cell_key(cell: CellSpec, recovery: bool) -> str:
    """Stable cell key from its site and configuration (or its explicit name)."""
    passive = "-passive" if cell.modes == 1 and cell.single_mode == "passive" else ""
    learned = "-learned" if cell.mode_cost == "learned" else ""
    base = cell.name or f"{cell.site}.{cell.map}.{cell.goals}.m{cell.modes}{passive}{learned}"
    return f"{base}.{'rec' if recovery else 'norec'}"


def _recovery_values(cell: CellSpec, default: bool) -> list[bool]:
    if cell.recovery is None:
        return [default]
    if isinstance(cell.recovery, bool):
        return [cell.recovery]
    return list(cell.recovery)


def expand_trials(spec: CampaignSpec) -> list[TrialConfig]:
    """All trials of ``spec`` in cell order; raises InvalidCampaignSpec on duplicate cells."""
    d = spec.defaults
    trials: list[TrialConfig] = []
    seen: set[str] = set()
    for cell in spec.cells:
        site = spec.site(cell.site)
        for recovery in _recovery_values(cell, d.recovery):
            key = cell_key(cell, recovery)
            if key in seen:
                raise InvalidCampaignSpec(
                    f"two cells resolve to {key!r}: give one of them a distinct 'name'"
                )
            seen.add(key)
            for k in range(cell.trials):
                goals = None
                if site.goal_sets is not None:
                    chosen = site.goal_sets[k % len(site.goal_sets)]
                    goals = tuple(chosen[:1] if cell.goals == "single" else chosen)
                trials.append(
                    TrialConfig(
                        trial_id=f"{key}/{k}",
                        cell=key,
                        replicate=k,
                        seed=trial_seed(spec.seed, site.name, k, spec.seeds),
                        site_name=site.name,
                        site_id=site.site_id,
                        size_m=site.size_m if site.size_m is not None else d.size_m,
                        goals=goals,
                        goal_count=cell.goals,
                        modes=cell.modes,
                        single_mode=cell.single_mode,
                        map_kind=cell.map,
                        localizer=cell.localizer or d.localizer,
                        recovery=recovery,
                        planner=cell.planner or d.planner,
                        plan_time_s=cell.plan_time_s or d.plan_time_s,
                        plan_budget=d.plan_budget,
                        max_sim_s=cell.max_sim_s or d.max_sim_s,
                        wall_timeout_s=cell.wall_timeout_s or d.wall_timeout_s,
                        leg_m=site.leg_m,
                        mode_cost=cell.mode_cost,
                    )
                )
    return trials


@dataclass
class TrialRecord:
    """The outcome of running one trial.

    Attributes:
        trial: The trial's configuration.
        state: "done" (the trial function returned a result) or "error" (it raised, its
            process died, or it passed its wall-clock limit).
        result: The trial function's JSON-able dict (MissionResult.to_dict()), or None.
        error: What went wrong for state "error" (traceback or exit code), else None.
        log_tail: The last part of the trial process's stdout/stderr.
        wall_s: Wall-clock time of the trial (s), process start to result.
        backend: "pool" or "ray".
    """

    trial: TrialConfig
    state: str
    result: dict[str, Any] | None
    error: str | None
    log_tail: str
    wall_s: float
    backend: str
