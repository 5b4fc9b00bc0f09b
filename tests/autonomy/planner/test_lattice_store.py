"""The map's lattice graph: built once over the whole map, stored in its cache folder."""

from __future__ import annotations

from pathlib import Path

from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.lattice_seed import LatticeConfig, LatticeGraphs, lattice_seed
from server.autonomy.planner.lattice_store import graph_path
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.planner.test_lattice_seed import GOAL, START, _wall_map


def _seed(tmap: TerrainMap, graphs: LatticeGraphs | None = None) -> tuple[list | None, LatticeGraphs, Planner]:
    planner = Planner(tmap)
    graphs = graphs or LatticeGraphs(bounds_xy=planner.bounds_xy)
    v, c = StateValidity(planner.settler, 2), MotionChecker(planner.settler, 2)
    return lattice_seed(v, c, START, GOAL, planner.bounds_xy, LatticeConfig(box_margin_m=1.0), graphs), graphs, planner


def test_the_whole_map_graph_is_built_once_and_loaded_by_later_planners(tmp_path: Path) -> None:
    m = _wall_map()
    m.metadata["cache_dir"] = str(tmp_path)
    chain, graphs, planner = _seed(m)
    # A 1 m box margin holds no way round the wall: only the whole map's graph finds the gap.
    assert chain is not None and graphs.built == 0 and graphs.loaded == 1
    path = graph_path(planner.settler, MotionChecker(planner.settler, 2))
    assert path is not None and path.is_file()
    again, graphs2, _ = _seed(m)  # a new Planner (another process): read from the folder
    assert again == chain and graphs2.loaded == 1 and graphs2.built == 0
    stamp = path.stat().st_mtime_ns
    _seed(m)
    assert path.stat().st_mtime_ns == stamp  # not written again
    # The map rebuilt in the same folder without the gap: a new key, a new graph, no seed.
    closed = _wall_map(gap=False)
    closed.metadata["cache_dir"] = str(tmp_path)
    none, _, _ = _seed(closed)
    assert none is None and path.stat().st_mtime_ns != stamp


def test_a_map_without_a_cache_folder_builds_per_query_box() -> None:
    chain, graphs, _ = _seed(_wall_map())
    # The query's box (1 m margin) is too narrow for a grid: the whole map's graph is built,
    # in memory only.
    assert chain is not None and graphs.loaded == 0 and graphs.built == 1
    assert not list(Path(".").glob("lattice_graph_*.npz"))
