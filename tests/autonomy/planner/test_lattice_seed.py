"""Lattice seeds: a grid path through a gap in a wall the wheels cannot climb."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.lattice_seed import (
    LatticeConfig,
    LatticeGraphs,
    _attach,
    fan_states,
    lattice_seed,
    query_box,
    shortcut,
)
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.traversability import build_traversability_graph
from server.autonomy.recovery import KeepOut, apply_keep_outs
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from server.autonomy.transforms import wrap_angle

RES = 0.05
WALL_X = (5.0, 5.4)  # a 0.4 m thick, 0.3 m tall wall across y ...
GAP_Y = (5.5, 8.0)  # ... except this 2.5 m gap at the top end
START = (2.5, 2.0, 0.0)
GOAL = (8.5, 2.0, 0.0)


def _wall_map(gap: bool = True) -> TerrainMap:
    n_x, n_y = int(10.0 / RES) + 1, int(8.0 / RES) + 1
    x = np.arange(n_x)[:, None] * RES
    y = np.arange(n_y)[None, :] * RES
    wall = (x >= WALL_X[0]) & (x <= WALL_X[1]) & np.ones_like(y, dtype=bool)
    if gap:
        wall &= ~((y >= GAP_Y[0]) & (y <= GAP_Y[1]))
    return TerrainMap.from_heightfield(np.where(wall, 0.3, 0.0), RES)


@pytest.fixture(scope="module")
def wall_map() -> TerrainMap:
    return _wall_map()


def _tools(tmap: TerrainMap) -> tuple[StateValidity, MotionChecker, Planner]:
    planner = Planner(tmap, SPEC)
    return StateValidity(planner.settler, 2), MotionChecker(planner.settler, 2), planner


def test_the_seed_goes_through_the_gap_and_every_motion_is_valid(wall_map: TerrainMap) -> None:
    validity, checker, planner = _tools(wall_map)
    assert not checker.check(START, GOAL).valid  # straight across the wall: refused
    chain = lattice_seed(validity, checker, START, GOAL, planner.bounds_xy)
    assert chain is not None
    assert chain[0] == START and chain[-1] == GOAL
    assert all(checker.check(a, b).valid for a, b in zip(chain[:-1], chain[1:], strict=True))
    # No wheel ever touches the wall: the rover drives round through the gap.
    for a, b in zip(chain[:-1], chain[1:], strict=True):
        contacts = checker.check(a, b).result.contacts_world
        assert np.nanmax(contacts[..., 2]) < 0.05, (a, b)
    assert max(s[1] for s in chain) > GAP_Y[0]
    assert len(chain) <= 8  # shortcut: a handful of states, not the grid's ~40 nodes


def test_a_kept_graph_serves_later_seeds_inside_its_box(wall_map: TerrainMap) -> None:
    validity, checker, planner = _tools(wall_map)
    graphs = LatticeGraphs(max_graphs=3)
    cfg = LatticeConfig(box_margin_m=5.5)  # box x 0-10, y 0-7.5 (holds the gap): not the whole map
    first = lattice_seed(validity, checker, START, GOAL, planner.bounds_xy, cfg, graphs=graphs)
    assert first is not None and graphs.built == 1
    again = lattice_seed(validity, checker, (3.0, 1.5, 0.0), (8.0, 2.0, 0.0), planner.bounds_xy, cfg,
                         graphs=graphs)
    assert again is not None and graphs.built == 1  # inside the first query's box
    lattice_seed(validity, checker, (2.5, 7.2, 0.0), (8.5, 7.2, 0.0), planner.bounds_xy, cfg, graphs=graphs)
    assert graphs.built == 2  # its box reaches y 8: outside the first one
    one_mode = MotionChecker(planner.settler, 1, single_mode="active")
    lattice_seed(StateValidity(planner.settler, 1, single_mode="active"), one_mode, START, GOAL,
                 planner.bounds_xy, cfg, graphs=graphs)
    assert graphs.built == 3  # another mode policy: its own graph


def test_planner_falls_back_to_the_lattice_and_the_path_settles(wall_map: TerrainMap) -> None:
    # 5 motion checks are too few for ABIT* alone to find the detour (a budget in motions,
    # not seconds: with the compiled checker it sometimes did within 0.05 s of wall clock)
    alone = Planner(wall_map, SPEC).plan(START, [GOAL[:2]], planner="abitstar", time_s=0.05,
                                         stop_at_first=True, seed=0, max_motions=5)
    assert alone.status != "exact"
    planner = Planner(wall_map, SPEC)
    path = planner.plan(START, [GOAL[:2]], planner="abitstar", time_s=0.05,
                        stop_at_first=True, seed=0, lattice_fallback=True, max_motions=5)
    assert path.status == "exact"
    assert planner.lattice_graphs.built >= 1
    xs = np.array([p.pose.x for p in path.poses])
    ys = np.array([p.pose.y for p in path.poses])
    yaws = np.array([p.pose.yaw for p in path.poses])
    assert Settler(wall_map, SPEC).settle(xs, ys, yaws).ok.all()
    assert path.length_m > 2 * (GAP_Y[0] - START[1])  # the detour up to the gap and back
    assert path.first_solution_s is not None and path.first_solution_s <= path.plan_time_s


def test_no_seed_when_the_wall_has_no_gap() -> None:
    tmap = _wall_map(gap=False)
    validity, checker, planner = _tools(tmap)
    assert lattice_seed(validity, checker, START, GOAL, planner.bounds_xy,
                        LatticeConfig(box_margin_m=1.0)) is None


def test_shortcut_on_open_ground_keeps_only_the_ends(wall_map: TerrainMap) -> None:
    _, checker, _ = _tools(wall_map)
    stairs = [(1.0 + 0.5 * k, 1.0 + 0.5 * (k // 2), 0.0) for k in range(7)]
    assert shortcut(stairs, checker) == [stairs[0], stairs[-1]]
    assert shortcut(stairs[:2], checker) == stairs[:2]


def test_query_box_is_grown_and_clipped() -> None:
    bounds = ((0.0, 0.0), (10.0, 8.0))
    assert query_box((2.0, 3.0, 0.0), (6.0, 1.0, 0.0), 1.0, bounds) == ((1.0, 0.0), (7.0, 4.0))
    assert query_box((2.0, 3.0, 0.0), (6.0, 1.0, 0.0), 50.0, bounds) == bounds


# A rover wedged in a dead-end slot, 1.44 m wide (the rover's outline is 1.27 m), cut into
# a 0.3 m plateau at 22.5 deg, off the grid's 45 deg headings: it cannot turn in the slot,
# so it can only leave straight ahead, and no grid node near it is joined by a motion.
SLOT_YAW = float(np.radians(22.5))
SLOT_START = (4.4, 4.0, SLOT_YAW)
SLOT_GOAL = (9.0, 4.0, 0.0)
FAN = LatticeConfig(box_margin_m=3.0, fan_lengths_m=(1.0, 2.0, 3.0))


def _slot_map(half_width_m: float = 0.72) -> TerrainMap:
    n_x, n_y = int(12.0 / RES) + 1, int(8.0 / RES) + 1
    x = np.arange(n_x)[:, None] * RES + np.zeros(n_y)[None, :]
    y = np.arange(n_y)[None, :] * RES + np.zeros(n_x)[:, None]
    c, s = np.cos(SLOT_YAW), np.sin(SLOT_YAW)
    u = (x - SLOT_START[0]) * c + (y - SLOT_START[1]) * s
    v = -(x - SLOT_START[0]) * s + (y - SLOT_START[1]) * c
    low = ((u > -1.2) & (np.abs(v) < half_width_m)) | (x >= 6.0)
    return TerrainMap.from_heightfield(np.where(low, 0.0, 0.3), RES)


@pytest.fixture(scope="module")
def slot_map() -> TerrainMap:
    return _slot_map()


def test_a_wedged_start_leaves_through_the_fan(slot_map: TerrainMap) -> None:
    validity, checker, planner = _tools(slot_map)
    graph = build_traversability_graph(validity, checker, planner.bounds_xy, FAN.graph)
    direct, _ = _attach(graph, checker, SLOT_START, FAN.attach_radius_m, to_graph=True)
    assert direct.size == 0  # the case the fan is for: no grid node joins the start
    assert lattice_seed(validity, checker, SLOT_START, SLOT_GOAL, planner.bounds_xy,
                        replace(FAN, fan_lengths_m=())) is None
    chain = lattice_seed(validity, checker, SLOT_START, SLOT_GOAL, planner.bounds_xy, FAN)
    assert chain is not None and chain[0] == SLOT_START and chain[-1] == SLOT_GOAL
    checks = [checker.check(a, b) for a, b in zip(chain[:-1], chain[1:], strict=True)]
    assert all(c.valid for c in checks)
    # The first motion drives out along the slot, turning by a few degrees at most, and no
    # wheel ever touches the plateau.
    first = checks[0]
    assert np.allclose(first.poses.yaw[first.poses.kind < 2], SLOT_YAW, atol=0.06)
    for c in checks:
        assert np.nanmax(c.result.contacts_world[..., 2]) < 0.05


def test_a_wedged_start_in_a_dead_end_of_the_grid_still_leaves() -> None:
    # 1.6 m wide: two grid nodes in the slot join the start, but they lead nowhere.
    tmap = _slot_map(half_width_m=0.8)
    validity, checker, planner = _tools(tmap)
    graph = build_traversability_graph(validity, checker, planner.bounds_xy, FAN.graph)
    direct, _ = _attach(graph, checker, SLOT_START, FAN.attach_radius_m, to_graph=True)
    assert direct.size > 0
    assert not any(np.isin(graph.reachable_from(int(d)),
                           np.flatnonzero(graph.poses[:, 0] > 7.0)).any() for d in direct)
    chain = lattice_seed(validity, checker, SLOT_START, SLOT_GOAL, planner.bounds_xy, FAN)
    assert chain is not None and chain[-1] == SLOT_GOAL
    assert all(checker.check(a, b).valid for a, b in zip(chain[:-1], chain[1:], strict=True))


def test_fan_states_are_valid_motions_longest_first(slot_map: TerrainMap) -> None:
    _, checker, _ = _tools(slot_map)
    out = fan_states(checker, SLOT_START, FAN, outward=True)
    assert out  # straight along the slot
    lengths = [np.hypot(s[0] - SLOT_START[0], s[1] - SLOT_START[1]) for s, _ in out]
    assert lengths == sorted(lengths, reverse=True)
    for s, cost in out:
        chk = checker.check(SLOT_START, s)
        assert chk.valid and cost == pytest.approx(chk.cost)
        assert abs(float(wrap_angle(s[2] - SLOT_YAW))) < 0.2  # only along the slot
    inward = fan_states(checker, (8.0, 2.0, 0.0), replace(FAN, fan_max_ends=5), outward=False)
    assert len(inward) == 5  # open ground: capped
    assert all(checker.check(s, (8.0, 2.0, 0.0)).valid for s, _ in inward)


def test_a_free_goal_yaw_is_reached_at_a_yaw_the_grid_ends_in(slot_map: TerrainMap) -> None:
    # A goal at the slot's closed end facing out of it: settleable, but no motion ends
    # there (the rover drives in facing in, and cannot turn in the slot).
    validity, checker, planner = _tools(slot_map)
    goal = (SLOT_START[0] - 0.3 * np.cos(SLOT_YAW), SLOT_START[1] - 0.3 * np.sin(SLOT_YAW),
            SLOT_YAW)
    assert validity(*goal)
    start = (8.0, 4.5, np.pi)
    assert lattice_seed(validity, checker, start, goal, planner.bounds_xy, FAN) is None
    chain = lattice_seed(validity, checker, start, goal, planner.bounds_xy, FAN, free_goal_yaw=True)
    assert chain is not None and chain[-1][:2] == goal[:2]
    assert abs(float(wrap_angle(chain[-1][2] - SLOT_YAW - np.pi))) < 0.3  # facing in
    assert all(checker.check(a, b).valid for a, b in zip(chain[:-1], chain[1:], strict=True))


def test_the_planner_leaves_a_wedged_start_and_the_path_settles(slot_map: TerrainMap) -> None:
    planner = Planner(slot_map, SPEC)
    path = planner.plan(SLOT_START, [SLOT_GOAL[:2]], time_s=0.5, stop_at_first=True, seed=0,
                        lattice_fallback=True)
    assert path.status == "exact"
    first = path.poses[0].pose
    assert (first.x, first.y) == pytest.approx(SLOT_START[:2])
    xs, ys, yaws = (np.array([getattr(p.pose, f) for p in path.poses]) for f in ("x", "y", "yaw"))
    assert Settler(slot_map, SPEC).settle(xs, ys, yaws).ok.all()
    end = path.poses[-1].pose
    assert np.hypot(end.x - SLOT_GOAL[0], end.y - SLOT_GOAL[1]) < 1e-6


def test_a_keep_out_in_the_gap_patches_the_kept_graph_instead_of_rebuilding_it(wall_map: TerrainMap) -> None:
    validity, checker, planner = _tools(wall_map)
    graphs = LatticeGraphs()
    assert lattice_seed(validity, checker, START, GOAL, planner.bounds_xy, graphs=graphs) is not None
    plug = (KeepOut(5.2, 6.75, 0.9, 1.0, "hub_snag"),)  # fills the gap (2.5 m wide)
    view = planner.settler_for(plug)
    kv, kc = StateValidity(view, 2), MotionChecker(view, 2)
    assert lattice_seed(kv, kc, START, GOAL, planner.bounds_xy, graphs=graphs) is None
    assert graphs.built == 1 and graphs.patches == 1  # patched, not rebuilt
    # The patch is the base graph minus what the pillar blocks: equal to a graph built on the
    # map with the pillar written in, over the base graph's nodes.
    bounds = planner.bounds_xy
    base = build_traversability_graph(validity, checker, bounds)
    patched = graphs.patched(base, kv, kc)
    fresh_s = Settler(apply_keep_outs(wall_map, plug), SPEC)
    fresh = build_traversability_graph(StateValidity(fresh_s, 2), MotionChecker(fresh_s, 2), bounds)
    index = {tuple(p): i for i, p in enumerate(base.poses.tolist())}
    assert all(tuple(p) in index for p in fresh.poses.tolist())  # the pillar adds no node here
    f = fresh.adjacency.tocoo()
    fresh_edges = {(index[tuple(fresh.poses[a])], index[tuple(fresh.poses[b])]) for a, b in zip(f.row, f.col, strict=True)}
    p = patched.adjacency.tocoo()
    assert set(zip(p.row.tolist(), p.col.tolist(), strict=True)) == fresh_edges
    assert patched.edge_count < base.edge_count


def test_planner_plans_round_keep_outs_on_its_own_grids(wall_map: TerrainMap) -> None:
    planner = Planner(wall_map, SPEC)  # budgets in motions (10 s only caps them): load-proof
    free = planner.plan(START, [GOAL[:2]], planner="abitstar", time_s=10.0, stop_at_first=True, seed=0,
                        lattice_fallback=True, max_motions=400)
    assert free.status == "exact"
    plug = (KeepOut(5.2, 6.75, 0.9, 1.0, "hub_snag"),)
    blocked = planner.plan(START, [GOAL[:2]], planner="abitstar", time_s=10.0, stop_at_first=True, seed=0,
                           lattice_fallback=True, max_motions=400, keep_outs=plug)
    assert blocked.status == "failed"  # the only gap is shut
    assert blocked.reason.startswith("abitstar found no path to goal 1 of 1 within its budget of 400 motion checks")
    assert "the 0.5 m lattice grid connects no path either" in blocked.reason
    assert free.reason == "" and blocked.to_dict()["reason"] == blocked.reason
    side = (KeepOut(3.5, 4.0, 0.6, 1.0, "hub_snag"),)  # beside the detour's way up
    path = planner.plan(START, [GOAL[:2]], planner="abitstar", time_s=10.0, stop_at_first=True, seed=0,
                        lattice_fallback=True, max_motions=400, keep_outs=side)
    assert path.status == "exact"
    xy = np.array([[p.pose.x, p.pose.y] for p in path.poses])
    assert np.hypot(xy[:, 0] - 3.5, xy[:, 1] - 4.0).min() > 0.6  # the rover's centre stays out
    assert planner.settler_for(side).tables.sdf is planner.settler.tables.sdf  # no map copy
    assert planner.lattice_graphs.built == 1  # one graph for the map, patched per keep-out set


def test_a_failed_search_joins_the_goal_only_to_nodes_it_reached() -> None:
    planner = Planner(_wall_map(gap=False))
    graphs = LatticeGraphs()
    v, c = StateValidity(planner.settler, 2), MotionChecker(planner.settler, 2)
    lattice_seed(v, c, (2.5, 7.0, 0.0), (3.0, 7.0, 0.0), planner.bounds_xy, graphs=graphs)  # the graph, held
    v, c = StateValidity(planner.settler, 2), MotionChecker(planner.settler, 2)
    assert lattice_seed(v, c, START, GOAL, planner.bounds_xy, graphs=graphs) is None
    # Joining the goal's side (its yaws, its fan) to every node near it checked 3,060 motions
    # here; the nodes beyond the wall were never reached, so none of those can end a path.
    assert c.motions_checked <= 1600 and graphs.built == 1


def test_lattice_first_seeds_the_leg_before_the_planner_searches(wall_map: TerrainMap) -> None:
    planner = Planner(wall_map, SPEC)
    path = planner.plan(START, [GOAL[:2]], planner="abitstar", time_s=10.0, stop_at_first=True, seed=0,
                        lattice_first=True, max_motions=400)
    assert path.status == "exact" and planner.lattice_graphs.built == 1
    assert path.counters["motions_to_first_solution"] == 0  # the grid's path is the first solution
    assert path.length_m > 2 * (GAP_Y[0] - START[1])  # through the gap
    shut = planner.plan(START, [GOAL[:2]], planner="abitstar", time_s=10.0, stop_at_first=True, seed=0,
                        lattice_first=True, max_motions=400,
                        keep_outs=(KeepOut(5.2, 6.75, 0.9, 1.0, "hub_snag"),))
    assert shut.status == "failed" and "lattice grid connects no path" in shut.reason
    assert "budget of 400 motion checks" in shut.reason  # then ABIT* alone, which fails too
