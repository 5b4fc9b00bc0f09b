"""Goals that can be reached: a drawn goal behind a wall is redrawn, and the redraw counted."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.terrain_map import TerrainMap
from server.campaign.goal_check import GoalChecker, draw_connected_goals
from server.sim.sites.goals import pick_goals

RES = 0.05
WALL_X = (5.0, 5.4)  # a 0.4 m thick, 0.3 m tall wall across the whole map: no way round
START = (2.5, 4.0, 0.0)
LEFT = [(2.0 + 0.25 * i, 1.5 + 0.5 * j) for i in range(2) for j in range(11)]  # x 2.0-2.25
RIGHT = [(8.0 + 0.25 * i, 1.5 + 0.5 * j) for i in range(2) for j in range(11)]  # x 8.0-8.25


@pytest.fixture(scope="module")
def wall_map() -> TerrainMap:
    n_x, n_y = int(10.0 / RES) + 1, int(8.0 / RES) + 1
    x = np.arange(n_x)[:, None] * RES
    wall = (x >= WALL_X[0]) & (x <= WALL_X[1]) & np.ones((1, n_y), dtype=bool)
    return TerrainMap.from_heightfield(np.where(wall, 0.3, 0.0), RES)


def _site(ground: list[tuple[float, float]]) -> SimpleNamespace:
    return SimpleNamespace(site_id=0, seed=0, size_m=10.0, fragile=(),
                           mission=SimpleNamespace(start=START, goals=()),
                           drivable_xy=np.asarray(ground, dtype=np.float32))


def test_a_goal_behind_the_wall_is_redrawn_and_counted(wall_map: TerrainMap) -> None:
    site = _site(RIGHT + LEFT)
    # the draw the campaign made before the check: seed 1 picks a goal behind the wall first
    first = pick_goals(site, np.random.default_rng(1), 1, 1.0, 7.0)  # type: ignore[arg-type]
    assert first[0][0] > WALL_X[1]
    draw = draw_connected_goals(site, wall_map, np.random.default_rng(1), 1, 1.0, 7.0)
    assert draw.redraws >= 1 and len(draw.rejected) == draw.redraws
    assert draw.rejected[0]["goal"] == list(first[0]) and draw.rejected[0]["leg"] == 0
    assert all(g[0] < WALL_X[0] for g in draw.goals)  # on the start's side
    check = GoalChecker(wall_map)
    assert check.leg(START, draw.goals[0]) is None
    assert check.leg(START, first[0]) is not None
    again = draw_connected_goals(site, wall_map, np.random.default_rng(1), 1, 1.0, 7.0)
    assert again.goals == draw.goals and again.redraws == draw.redraws  # deterministic
    d = draw.to_dict()
    assert d["redraws"] == draw.redraws and d["goals"] == [list(g) for g in draw.goals]


def test_a_multi_goal_draw_checks_every_leg_and_keeps_the_single_goal(wall_map: TerrainMap) -> None:
    site = _site(RIGHT + LEFT)
    single = draw_connected_goals(site, wall_map, np.random.default_rng(1), 1, 1.0, 7.0)
    multi = draw_connected_goals(site, wall_map, np.random.default_rng(1), 2, 1.0, 7.0)
    assert len(multi.goals) == 2 and multi.goals[0] == single.goals[0]  # common goals
    assert all(g[0] < WALL_X[0] for g in multi.goals)
    assert multi.redraws >= single.redraws and {r["leg"] for r in multi.rejected} <= {0, 1}


def test_no_connected_goal_is_a_clear_error(wall_map: TerrainMap) -> None:
    with pytest.raises(InvalidInput, match="none of 3 drawn goals connects to its start"):
        draw_connected_goals(_site(RIGHT), wall_map, np.random.default_rng(0), 1, 1.0, 7.0,
                             max_redraws=2)
    with pytest.raises(InvalidInput, match="no drivable point lies 20.0-30.0 m"):
        draw_connected_goals(_site(LEFT), wall_map, np.random.default_rng(0), 1, 20.0, 30.0)
    with pytest.raises(InvalidInput, match="no start"):
        draw_connected_goals(SimpleNamespace(site_id=0, seed=0, mission=None), wall_map,
                             np.random.default_rng(0), 1, 1.0, 7.0)


def test_trials_with_explicit_goals_draw_nothing() -> None:
    from server.campaign.mission_trial import goal_draw
    from server.campaign.spec import parse_spec
    from server.campaign.trials import expand_trials

    spec = parse_spec({"name": "g", "sites": [{"name": "a", "site_id": 1, "size_m": 12,
                                               "goal_sets": [[[6.0, 6.0]]]}],
                       "cells": [{"site": "a", "trials": 1}]})
    assert goal_draw(expand_trials(spec)[0]) is None
