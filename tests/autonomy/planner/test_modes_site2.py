"""Mode choice on a rough (site-2) survey map: two modes never cost more than one."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.path import Mode
from server.autonomy.planner import Planner
from server.autonomy.settle_types import MODE_PASSIVE
from server.autonomy.terrain_map import TerrainMap


@pytest.fixture(scope="module")
def site2_map() -> TerrainMap:
    from server.sim.site_map import load_or_build_site_map

    return load_or_build_site_map(2, seed=0, size_m=16.0)


def test_two_mode_plan_costs_no_more_than_one_mode_plan(site2_map: TerrainMap) -> None:
    planner = Planner(site2_map)
    rng = np.random.default_rng(0)
    n = 3000
    x, y, a = rng.uniform(2, 14, n), rng.uniform(2, 14, n), rng.uniform(-3, 3, n)
    r = planner.settler.settle(x, y, a)
    passive = np.c_[x, y, a][r.ok & (r.mode == MODE_PASSIVE)]
    compared, one_mode_solved = 0, 0
    for i in range(0, len(passive) - 1, 2):
        s, g = passive[i], passive[i + 1]
        if not 1.0 < np.hypot(*(s[:2] - g[:2])) < 2.5:
            continue
        one = planner.plan(tuple(s), [tuple(g)], time_s=1.5, modes=1, seed=0)
        two = planner.plan(tuple(s), [tuple(g)], time_s=1.5, modes=2, seed=0)
        assert two.status == "exact"
        assert two.cost <= one.cost + 1e-6, (s, g, one.cost, two.cost)
        assert all(p.mode == Mode.PASSIVE for p in one.poses)
        compared += 1
        one_mode_solved += one.status == "exact"
        if compared >= 3:
            break
    # On site 2 the passive-only poses form small islands: one mode rarely connects even
    # 1-2.5 m queries, while two modes solve every one (the paper's site-2 observation).
    assert compared >= 3

