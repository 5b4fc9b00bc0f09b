import copy
import math

import numpy as np

from server.autonomy.local_goal import LocalGoalParams, local_subgoals
from server.autonomy.terrain_map import UNOBSERVED, TerrainMap


def _partly_observed() -> TerrainMap:
    m = TerrainMap.from_heightfield(np.zeros((161, 161)), 0.05)  # 8 m x 8 m flat
    m = copy.copy(m)
    m.state = m.state.copy()
    m.state[100:] = UNOBSERVED  # x >= 5 m unseen
    return m


def test_goal_itself_when_observed() -> None:
    m = _partly_observed()
    out = local_subgoals(m, (1.0, 4.0, 0.0), (3.0, 4.0))
    assert out[0] == (3.0, 4.0)


def test_subgoal_is_the_observed_point_nearest_the_goal() -> None:
    m = _partly_observed()
    p = LocalGoalParams(horizon_m=6.0, clear_radius_m=0.5)
    out = local_subgoals(m, (1.0, 4.0, 0.0), (12.0, 4.0), p)
    assert 1 <= len(out) <= p.max_candidates
    best = out[0]
    # On the goal bearing, as far as the map is observed around it (x + 0.5 m < 5 m).
    assert abs(best[1] - 4.0) < 1e-9 and 4.0 <= best[0] <= 4.5 + 1e-9
    rem = [math.hypot(12.0 - x, 4.0 - y) for x, y in out]
    assert rem == sorted(rem)


def test_nothing_observed_gives_no_subgoal() -> None:
    m = _partly_observed()
    m.state[:] = UNOBSERVED
    assert local_subgoals(m, (1.0, 4.0, 0.0), (12.0, 4.0)) == []
    assert local_subgoals(None, (1.0, 4.0, 0.0), (12.0, 4.0)) == []
