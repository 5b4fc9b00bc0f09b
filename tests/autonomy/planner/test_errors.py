"""Bad planner inputs raise typed errors that say what to do."""

from __future__ import annotations

import pytest

from server.autonomy.errors import GoalNotTraversable, InvalidInput, OutsideMap
from server.autonomy.planner import Planner
from server.autonomy.terrain_map import TerrainMap


@pytest.fixture(scope="module")
def planner(bumpy_map: TerrainMap) -> Planner:
    return Planner(bumpy_map)


def test_start_or_goal_outside_the_map(planner: Planner) -> None:
    with pytest.raises(OutsideMap, match="start .* outside the map"):
        planner.plan((-3.0, 1.0, 0.0), [(5.0, 5.0)], time_s=0.5)
    with pytest.raises(OutsideMap, match="goal 2"):
        planner.plan((1.2, 1.2, 0.0), [(5.0, 5.0), (5.0, 14.0)], time_s=0.5)


def test_goal_that_cannot_settle_names_reason_and_nearest_point(planner: Planner) -> None:
    # Too close to the edge: the footprint leaves the map; 1 m further in, it settles.
    with pytest.raises(GoalNotTraversable, match=r"goal 1 .*outside_map.*nearest settleable pose within 1 m is \("):
        planner.plan((1.2, 1.2, 0.0), [(9.9, 5.0)], time_s=0.5)


def test_bad_arguments(planner: Planner) -> None:
    with pytest.raises(InvalidInput, match="unknown planner"):
        planner.plan((1.2, 1.2, 0.0), [(5.0, 5.0)], planner="astar")
    with pytest.raises(InvalidInput, match="time_s"):
        planner.plan((1.2, 1.2, 0.0), [(5.0, 5.0)], time_s=0.0)
    with pytest.raises(InvalidInput, match="modes"):
        planner.plan((1.2, 1.2, 0.0), [(5.0, 5.0)], modes=3)
    with pytest.raises(InvalidInput, match="goals"):
        planner.plan((1.2, 1.2, 0.0), [])
