"""Warm-start seeds: ends snapped to the leg, motions re-checked, bad seeds rejected."""

from __future__ import annotations

import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.warm_start import chain_cost, seed_states
from server.autonomy.terrain_map import TerrainMap


def test_seed_ends_snap_to_the_leg_and_bad_ends_are_rejected() -> None:
    start, goal = (1.0, 1.0, 0.5), (4.0, 1.0, 0.0)
    s = seed_states([(1.01, 1.0, 0.0), (2.5, 1.2, 0.1), (4.0, 1.02, 1.0)], start, goal)
    assert s == [start, (2.5, 1.2, 0.1), goal]
    with pytest.raises(InvalidInput, match="start"):
        seed_states([(1.5, 1.0, 0.0), goal], start, goal)
    with pytest.raises(InvalidInput, match="goal"):
        seed_states([start, (3.0, 1.0, 0.0)], start, goal)
    with pytest.raises(InvalidInput, match="two states"):
        seed_states([start], start, goal)


def test_chain_cost_sums_valid_motions_and_refuses_an_invalid_one(mild_map: TerrainMap) -> None:
    planner = Planner(mild_map)
    checker = MotionChecker(planner.settler, 2, planner.motion_config)
    a, b, c = (2.0, 5.0, 0.0), (3.0, 5.0, 0.0), (4.0, 5.0, 0.0)
    ab, bc = checker.evaluate(a, b), checker.evaluate(b, c)
    assert ab[0] and bc[0]
    assert chain_cost([a, b, c], checker) == pytest.approx(ab[1] + bc[1])
    assert chain_cost([a, (a[0], a[1], 1.0), (-3.0, 5.0, 0.0)], checker) is None  # leaves the map
