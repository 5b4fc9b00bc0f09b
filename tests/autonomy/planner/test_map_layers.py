"""The planner's per-map layers are made ready once per map, stored with it, and never built
by a plan: a Planner holding the stored graph plans its lattice fallbacks and keep-out replans
without building or loading one, and a rebuilt map gets a new graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.planner.lattice_seed import LatticeConfig, lattice_seed
from server.autonomy.planner.lattice_store import graph_path, load_graph
from server.autonomy.planner.map_layers import hold_map_graph, prepare_map_layers
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.traversability import patch_for_keep_outs
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.planner.test_lattice_seed import GOAL, START, _wall_map


def _cached_wall_map(folder: Path, gap: bool = True) -> TerrainMap:
    m = _wall_map(gap=gap)
    m.metadata["cache_dir"] = str(folder)
    return m


def test_prepare_stores_the_graph_once_and_a_holding_planner_never_builds_one(tmp_path: Path) -> None:
    m = _cached_wall_map(tmp_path)
    report, graph = prepare_map_layers(Settler(m, DEFAULT_SPEC))
    assert graph is not None and not report.graph_was_stored
    assert report.graph_nodes == graph.node_count and report.graph_edges == graph.edge_count > 0
    assert (tmp_path / "stand_layer.npz").is_file() and (tmp_path / "lattice_graph_both.npz").is_file()
    again, _ = prepare_map_layers(Settler(m, DEFAULT_SPEC))  # another process on the same map: read, not built
    assert again.graph_was_stored and again.graph_edges == report.graph_edges

    planner = Planner(m)
    held = hold_map_graph(planner)
    assert held.graph_was_stored and planner.lattice_graphs.loaded == 1
    loads = planner.lattice_graphs.loaded
    # The wall's gap is off a 1 m query box: only the whole map's graph (held) finds it.
    path = planner.plan(START[:3], [GOAL[:2]], time_s=5.0, max_motions=5, stop_at_first=True,
                        lattice_fallback=True)
    assert path.status == "exact"
    ko = KeepOut(x=5.0, y=1.0, radius_m=0.3, z_top_m=1.0)
    replan = planner.plan(START[:3], [GOAL[:2]], time_s=5.0, max_motions=5, stop_at_first=True,
                          lattice_fallback=True, keep_outs=(ko,))
    assert replan.status == "exact"
    graphs = planner.lattice_graphs
    assert graphs.built == 0 and graphs.loaded == loads and graphs.patches == 1


def test_a_rebuilt_map_gets_a_new_graph(tmp_path: Path) -> None:
    report, graph = prepare_map_layers(Settler(_cached_wall_map(tmp_path), DEFAULT_SPEC))
    path = tmp_path / "lattice_graph_both.npz"
    stamp = path.stat().st_mtime_ns
    closed = Settler(_cached_wall_map(tmp_path, gap=False), DEFAULT_SPEC)  # the map rebuilt in the same folder
    rebuilt, new = prepare_map_layers(closed)
    assert not rebuilt.graph_was_stored and path.stat().st_mtime_ns != stamp
    assert graph is not None and new is not None and new.edge_count < graph.edge_count  # the gap is gone
    checker = MotionChecker(closed, 2)
    assert graph_path(closed, checker) == path
    # The stored graph is the rebuilt map's: the wall has no gap, no lattice seed crosses it.
    v = StateValidity(closed, 2)
    assert lattice_seed(v, checker, START, GOAL, Planner(closed.map).bounds_xy, LatticeConfig(box_margin_m=1.0)) is None


def test_the_stored_and_patched_graphs_carry_their_nodes_modes(tmp_path: Path) -> None:
    m = _cached_wall_map(tmp_path)
    settler = Settler(m, DEFAULT_SPEC)
    _, graph = prepare_map_layers(settler)
    assert graph is not None and graph.active is not None
    v, c = StateValidity(settler, 2), MotionChecker(settler, 2)
    p = graph.poses
    ok, active = v.verdicts_and_modes(p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy())
    assert ok.all() and np.array_equal(graph.active, active)
    from server.autonomy.planner.lattice_store import graph_key

    loaded = load_graph(tmp_path / "lattice_graph_both.npz", graph_key(v, c, LatticeConfig().graph),
                        LatticeConfig().graph)
    assert loaded is not None and np.array_equal(loaded.active, graph.active)
    # A pillar on the wall's gap side: the patch re-settles only the nodes near it, and their
    # modes equal a settle of every node under the keep-out.
    ko_settler = settler.with_keep_outs((KeepOut(x=3.0, y=5.0, radius_m=0.4, z_top_m=1.0),))
    kv, kc = StateValidity(ko_settler, 2), MotionChecker(ko_settler, 2)
    settled: list[int] = []
    real = kv.verdicts_and_modes

    def counted(x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        settled.append(int(np.size(x)))
        return real(x, y, yaw)

    kv.verdicts_and_modes = counted  # type: ignore[method-assign]
    patched = patch_for_keep_outs(graph, kv, kc)
    kv.verdicts_and_modes = real  # type: ignore[method-assign]
    assert 0 < sum(settled) < p.shape[0] // 2  # the nodes near the pillar only
    _, want = kv.verdicts_and_modes(p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy())
    assert patched.active is not None and np.array_equal(patched.active, want)
