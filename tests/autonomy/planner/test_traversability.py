"""Traversability graph and the benchmark's feasible-query picker, on small real maps."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.benchmark import feasibility_graph, pick_queries
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.traversability import (
    GraphConfig,
    TraversabilityGraph,
    build_traversability_graph,
)
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.planner.maps import RES, bumpy_heights


@pytest.fixture(scope="module")
def walled_map() -> TerrainMap:
    """10 m x 10 m, mild mounds, cut in two by a 1.5 m high wall along x = 5 m."""
    h = bumpy_heights(10.0, seed=5, count=6)
    n = h.shape[0]
    x = np.arange(n) * RES
    h[(x > 4.8) & (x < 5.2), :] = 1.5
    return TerrainMap.from_heightfield(h, RES)


@pytest.fixture(scope="module")
def mild_planner(mild_map: TerrainMap) -> Planner:
    return Planner(mild_map)


@pytest.fixture(scope="module")
def mild_graph(mild_planner: Planner) -> TraversabilityGraph:
    return feasibility_graph(mild_planner, modes=2)


def test_picked_queries_have_a_graph_path_of_motions_the_checker_accepts(
    mild_planner: Planner, mild_graph: TraversabilityGraph
) -> None:
    g = mild_graph
    assert g.node_count > 1000 and g.edge_count > 2000
    queries = pick_queries(mild_planner, "mild", 3, seed=7, min_dist_m=4.0, max_dist_m=7.0, graph=g)
    assert len(queries) == 3
    checker = MotionChecker(mild_planner.settler, 2, mild_planner.motion_config)
    for q in queries:
        assert 4.0 <= np.hypot(q.goal[0] - q.start[0], q.goal[1] - q.start[1]) <= 7.0
        a = int(np.flatnonzero(np.all(np.isclose(g.poses, q.start), axis=1))[0])
        b = int(np.flatnonzero(np.all(np.isclose(g.poses, q.goal), axis=1))[0])
        nodes = g.path(a, b)
        assert nodes is not None and nodes[0] == a and nodes[-1] == b
        for u, v in zip(nodes[:-1], nodes[1:], strict=True):
            chk = checker.check(tuple(g.poses[u]), tuple(g.poses[v]))
            assert chk.valid, chk.failure


def test_picking_is_deterministic_from_the_seed(mild_planner: Planner, mild_graph: TraversabilityGraph) -> None:
    a = pick_queries(mild_planner, "mild", 3, seed=3, min_dist_m=4.0, max_dist_m=7.0, graph=mild_graph)
    b = pick_queries(mild_planner, "mild", 3, seed=3, min_dist_m=4.0, max_dist_m=7.0, graph=mild_graph)
    c = pick_queries(mild_planner, "mild", 3, seed=4, min_dist_m=4.0, max_dist_m=7.0, graph=mild_graph)
    assert a == b and a != c


def test_no_query_crosses_an_impassable_wall(walled_map: TerrainMap) -> None:
    planner = Planner(walled_map)
    graph = feasibility_graph(planner)
    side = graph.poses[:, 0] < 5.0
    start = int(np.flatnonzero(side)[0])
    reach = graph.reachable_from(start)
    assert side[reach].all()  # nothing beyond the wall is reachable
    queries = pick_queries(planner, "walled", 4, seed=1, min_dist_m=3.0, max_dist_m=6.0, graph=graph)
    for q in queries:
        assert (q.start[0] < 5.0) == (q.goal[0] < 5.0)
    with pytest.raises(InvalidInput, match="connected"):
        # 9-9.5 m queries exist only across the wall (each side is 3.75 m x 8 m of nodes).
        pick_queries(planner, "walled", 1, seed=1, min_dist_m=9.0, max_dist_m=9.5, graph=graph)


def test_batched_motion_checks_agree_with_single_checks(bumpy_map: TerrainMap) -> None:
    planner = Planner(bumpy_map)
    rng = np.random.default_rng(11)
    m = 120
    a = np.c_[rng.uniform(1.5, 8.5, (m, 2)), rng.uniform(-np.pi, np.pi, m)]
    step = rng.uniform(0.1, 1.2, m)
    ang = rng.uniform(-np.pi, np.pi, m)
    b = np.c_[a[:, 0] + step * np.cos(ang), a[:, 1] + step * np.sin(ang), rng.uniform(-np.pi, np.pi, m)]
    for modes in (1, 2):
        checker = MotionChecker(planner.settler, modes, planner.motion_config)
        batched = checker.check_batch(a, b)
        single = np.array([checker.check(tuple(u), tuple(v)).valid for u, v in zip(a, b, strict=True)])
        np.testing.assert_array_equal(batched, single)
        assert 0 < single.sum() < m


def test_bad_graph_settings_are_rejected(mild_planner: Planner) -> None:
    validity = StateValidity(mild_planner.settler, 2)
    checker = MotionChecker(mild_planner.settler, 2)
    with pytest.raises(InvalidInput, match="yaws"):
        build_traversability_graph(validity, checker, mild_planner.bounds_xy, GraphConfig(yaws=6))
    with pytest.raises(InvalidInput, match="spacing"):
        build_traversability_graph(validity, checker, mild_planner.bounds_xy, GraphConfig(spacing_m=0.0))
    with pytest.raises(InvalidInput, match="too small"):
        build_traversability_graph(validity, checker, ((0.0, 0.0), (1.5, 1.5)), GraphConfig())


def test_a_start_at_yaw_plus_pi_plans(mild_planner: Planner) -> None:
    # OMPL's SO(2) holds [-pi, pi); a start yaw of exactly +pi used to fail without planning.
    path = mild_planner.plan((5.0, 2.0, np.pi), [(5.0, 5.0, np.pi)], time_s=3.0, stop_at_first=True, seed=2)
    assert path.status == "exact" and path.counters["motions_checked"] > 0
