"""Lattice seeds: a grid path through a gap in a wall the wheels cannot climb."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.lattice_seed import (
    LatticeConfig,
    LatticeGraphs,
    lattice_seed,
    query_box,
    shortcut,
)
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap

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
    planner = Planner(wall_map, SPEC)
    path = planner.plan(START, [GOAL[:2]], planner="abitstar", time_s=0.05,
                        stop_at_first=True, seed=0, lattice_fallback=True)
    assert path.status == "exact"
    assert planner.lattice_graphs.built >= 1  # ABIT* alone did not solve it in 0.05 s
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
