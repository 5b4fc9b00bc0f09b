"""Mode choice on a rough (site-2) survey map: two modes never cost more than one.

Queries are drawn (seeded) from the passive-only traversability graph, so the one-mode
problem is solvable, and kept only when the passive rover cannot drive straight from start
to goal (the mode choice matters). The two-mode search gets the same time as the one-mode
search and is seeded with the one-mode plan (a passive path is valid with two modes), so it
starts from that cost and keeps improving: it may cross rough ground in active suspension
where that is cheaper than the passive detour.
"""

from __future__ import annotations

import pytest

from server.autonomy.path import Mode
from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.benchmark import feasibility_graph, pick_queries
from server.autonomy.terrain_map import TerrainMap

TIME_S = 3.0


@pytest.fixture(scope="module")
def site2_map() -> TerrainMap:
    from server.sim.site_map import load_or_build_site_map

    return load_or_build_site_map(2, seed=0, size_m=16.0)


def test_two_mode_plan_costs_no_more_than_one_mode_plan(site2_map: TerrainMap) -> None:
    planner = Planner(site2_map)
    graph = feasibility_graph(planner, modes=1, single_mode="passive")
    queries = pick_queries(planner, "site2", 8, seed=0, min_dist_m=2.0, max_dist_m=4.0, modes=1, graph=graph)
    passive = MotionChecker(planner.settler, 1, planner.motion_config, single_mode="passive")
    chosen = [q for q in queries if not passive.evaluate(q.start, q.goal)[0]][:2]
    assert len(chosen) == 2
    thr = planner.spec.active_suspension_threshold_m
    gains = []
    for i, q in enumerate(chosen):
        one = planner.plan(q.start, [q.goal], time_s=TIME_S, modes=1, single_mode="passive", seed=i)
        assert one.status == "exact"
        assert all(p.mode == Mode.PASSIVE for p in one.poses)
        two = planner.plan(q.start, [q.goal], time_s=TIME_S, modes=2, seed=i, warm_start=one)
        assert two.status == "exact"
        assert min(one.plan_time_s, two.plan_time_s) >= TIME_S - 0.05  # both searched the whole time
        assert two.cost <= one.cost + 1e-9, (q, one.cost, two.cost)
        for p in two.poses:
            assert (p.mode == Mode.ACTIVE) == (p.contact_spread_m > thr)
        gains.append(one.cost - two.cost)
    # On site 2 crossing in active suspension beats the passive detour on some query.
    assert max(gains) > 1e-3, gains

