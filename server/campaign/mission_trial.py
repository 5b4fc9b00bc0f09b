"""The real trial function: one TrialConfig -> ``run_mission`` -> a JSON-able result dict.

The dict is ``MissionResult.to_dict()`` (status and the paper IV metrics at the top level,
raw events, failure class) plus a ``figure`` entry with what the report's Fig. 4/5 need:
the start pose, the goals, the last plans and the trace downsampled to at most
``TRACE_SAMPLES`` samples. Runs inside the runner's child process.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.campaign.provenance import provenance
from server.campaign.trials import TrialConfig
from server.mission import MissionConfig, run_mission
from server.mission.intervention import interventions_for
from server.mission.mode_costs import mode_cost_provenance

TRACE_SAMPLES = 800
"""Most trace samples kept per trial for the figures."""
TRACE_DECIMALS = 4
"""Trace values are rounded to 0.1 mm / 0.1 ms (keeps the stored JSON small)."""
MAX_PLANS = 8
"""Most plans (the last ones) kept per trial for the figures."""
MULTI_GOALS = 2
"""Goals of a "multi" trial: two drawn with the site's ``leg_m``, or else the first two
suggested (25-45 m of legs on the 40 m sites;
the paper's longest multiple-goal trial drove 31 m, and all four suggested goals, 40-78 m,
would not fit the campaign's time budget)."""
GOAL_STREAM = 0x60A1
"""Second SeedSequence entropy word of the goal-drawing rng (apart from the mission's)."""


def goal_draw(trial: TrialConfig) -> Any:
    """The checked goal draw (``goal_check.GoalDraw``) of a trial that draws its goals
    (``leg_m``), else None. Loads (or builds) the site's survey map for the check."""
    if trial.goals is not None or trial.leg_m is None:
        return None
    # the goal check plans on the map (ompl, open3d): only in the trial's process
    from server.campaign.goal_check import draw_connected_goals
    from server.sim.site_map import load_or_build_site_map
    from server.sim.sites import generate_site

    site = generate_site(trial.site_id, trial.seed, trial.size_m)
    count = MULTI_GOALS if trial.goal_count == "multi" else 1
    rng = np.random.default_rng(np.random.SeedSequence([trial.seed, GOAL_STREAM]))
    tmap = load_or_build_site_map(trial.site_id, trial.seed, trial.size_m)
    return draw_connected_goals(site, tmap, rng, count, *trial.leg_m)


def resolve_goals(trial: TrialConfig) -> list[tuple[float, float]] | None:
    """The goals to pass to run_mission (x, y in G, m).

    Explicit goal sets are used as given. Otherwise the site is generated from the trial's
    seed (as run_mission does). With ``leg_m``, 1 ("single") or ``MULTI_GOALS`` ("multi")
    goals are drawn from its drivable ground with legs in that range, from an rng seeded by
    the trial's seed, and redrawn leg by leg until each connects (``goal_draw``; so every
    cell's trial k on a site drives the same first goal). Without,
    a "single" trial takes the first of the site's suggested goals and a "multi" trial the
    first ``MULTI_GOALS`` of them, in order.
    """
    if trial.goals is not None:
        return [tuple(g) for g in trial.goals]  # type: ignore[misc]
    from server.sim.sites import generate_site  # open3d, trimesh: only to draw goals

    site = generate_site(trial.site_id, trial.seed, trial.size_m)
    count = MULTI_GOALS if trial.goal_count == "multi" else 1
    if trial.leg_m is not None:
        return list(goal_draw(trial).goals)
    if site.mission is None or not site.mission.goals:
        raise InvalidInput(f"site {trial.site_id} seed {trial.seed} suggests no goal: give goal_sets")
    return [(float(x), float(y)) for x, y in site.mission.goals[:count]]


def mission_config(trial: TrialConfig,
                   goals: list[tuple[float, float]] | None = None) -> MissionConfig:
    """The MissionConfig of a trial; ``goals`` None resolves them (generating the site)."""
    return MissionConfig(
        site_id=trial.site_id, seed=trial.seed, size_m=trial.size_m,
        goals=resolve_goals(trial) if goals is None else goals,
        modes=trial.modes, single_mode=trial.single_mode, map_kind=trial.map_kind,
        localizer=trial.localizer, recovery=trial.recovery, planner=trial.planner, plan_time_s=trial.plan_time_s,
        plan_budget=trial.plan_budget, mode_cost=trial.mode_cost,
        max_sim_s=trial.max_sim_s, out_dir=None,
        # recovery OFF is the paper's system: the field team's interventions, simulated
        operator_interventions=interventions_for(trial.recovery),
    )


def _downsample(trace: dict[str, Any], n: int) -> dict[str, Any]:
    lengths = {len(np.asarray(v)) for k, v in trace.items() if k != "goals"}
    m = max(lengths) if lengths else 0
    idx = np.unique(np.linspace(0, m - 1, min(m, n)).round().astype(int)) if m else np.zeros(0, int)
    out: dict[str, Any] = {}
    for k, v in trace.items():
        a = np.asarray(v)
        if k != "goals" and len(a) == m:
            a = a[idx]
        out[k] = np.round(a, TRACE_DECIMALS).tolist() if a.dtype.kind == "f" else a.tolist()
    return out


def figure_payload(result: Any) -> dict[str, Any]:
    """What the report's figures need from one MissionResult (JSON-able)."""
    trace = dict(result.trace or {})
    cfg = result.config
    return {
        "trace": _downsample(trace, TRACE_SAMPLES),
        "plans": [p.to_dict() for p in result.plans[-MAX_PLANS:]],
        "goals": np.asarray(trace.get("goals", cfg.goals or []), dtype=float).reshape(-1, 2).tolist(),
        "start_xyz": np.asarray(trace.get("truth_xyz", np.zeros((0, 3))))[:1].tolist(),
    }


def run_trial(trial: TrialConfig) -> dict[str, Any]:
    """Run one trial with the real simulator; the runner's default trial function."""
    from server.sim.mission_world import open_sim_world  # pybullet: in the trial process only

    draw = goal_draw(trial)
    result = run_mission(mission_config(trial, None if draw is None else list(draw.goals)),
                         open_sim_world)
    out = result.to_dict()
    out["figure"] = figure_payload(result)
    if draw is not None:
        out["goal_draw"] = draw.to_dict()
        out["goal_redraws"] = draw.redraws
    out["provenance"] = provenance("campaign trial")
    out["mode_costs"] = mode_cost_provenance(trial.mode_cost)
    return out
