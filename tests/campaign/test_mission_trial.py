"""Which goals a campaign trial drives to (the site's suggested goals, by cell)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from server.campaign.mission_trial import MULTI_GOALS, resolve_goals
from server.campaign.trials import TrialConfig
from server.sim.sites import generate_site


def _trial(goal_count: str, goals: tuple[tuple[float, float], ...] | None = None) -> TrialConfig:
    return TrialConfig(trial_id="t/0", cell="t", replicate=0, seed=7, site_name="s3", site_id=3,
                       size_m=24.0, goals=goals, goal_count=goal_count,  # type: ignore[arg-type]
                       modes=1, map_kind="global", localizer="truth", recovery=True,
                       planner="abitstar", plan_time_s=1.0, max_sim_s=60.0, wall_timeout_s=60.0)


def test_single_and_multi_take_the_first_suggested_goals() -> None:
    mission = generate_site(3, 7, 24.0).mission
    assert mission is not None and len(mission.goals) >= MULTI_GOALS
    want = [(float(x), float(y)) for x, y in mission.goals]
    assert resolve_goals(_trial("single")) == want[:1]
    assert resolve_goals(_trial("multi")) == want[:MULTI_GOALS]


def test_explicit_goals_are_used_as_given() -> None:
    goals = ((1.0, 2.0), (3.0, 4.0), (5.0, 6.0))
    assert resolve_goals(_trial("multi", goals)) == list(goals)


def test_leg_range_draws_the_same_goals_for_every_cell_of_a_replicate() -> None:
    t = replace(_trial("single"), leg_m=(5.0, 8.0))
    single = resolve_goals(t)
    multi = resolve_goals(replace(t, goal_count="multi", cell="other", modes=2))
    assert len(single) == 1 and len(multi) == MULTI_GOALS and multi[0] == single[0]
    start = generate_site(3, 7, 24.0).mission.start[:2]  # type: ignore[union-attr]
    pts = np.array([start, *multi])
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.all((legs >= 5.0 - 1e-3) & (legs <= 8.0 + 1e-3))
    assert resolve_goals(replace(t, seed=8)) != single
