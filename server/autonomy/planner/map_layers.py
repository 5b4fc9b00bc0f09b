"""The planner's per-map layers, made ready when a map is built or loaded, never per plan.

Two layers depend only on the map, the rover and the plan's mode options: the stand layer
(``stand_layer``) and the whole map's lattice graph (``lattice_store``, the grid the lattice
fallback and the goal check search). Both are stored in the map's cache folder under the
map's fingerprint, so a rebuilt map gets new ones. ``prepare_map_layers`` loads them, or
builds and stores the missing ones, for one set of mode options: the API's site worker calls
it when it loads a map (for the default plan options), before any plan asks; the plan worker
calls ``hold_map_graph`` when it makes a map's Planner, which then holds the stored graph (a
file read) for its plans, keep-out replans patching it locally
(``LatticeGraphs.patched``). Frames: G; metres.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from server.autonomy.energy_model import ModeCostGrid
from server.autonomy.mode_policy import DEFAULT_MODES, DEFAULT_SINGLE_MODE
from server.autonomy.planner.lattice_seed import LatticeConfig
from server.autonomy.planner.lattice_store import graph_path, map_graph
from server.autonomy.planner.motion import MotionChecker, MotionConfig
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.stand_layer import stand_layer_for
from server.autonomy.planner.traversability import TraversabilityGraph
from server.autonomy.settle import Settler


@dataclass(frozen=True)
class LayersReport:
    """What ``prepare_map_layers`` did: wall times (s), whether each layer came from the map's
    folder, and the graph's size (None: the map has no cache folder, nothing is stored)."""

    stand_layer_s: float
    graph_s: float
    graph_was_stored: bool
    graph_nodes: int | None
    graph_edges: int | None
    graph_file_bytes: int | None

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def map_bounds(settler: Settler) -> tuple[tuple[float, float], tuple[float, float]]:
    """((xmin, ymin), (xmax, ymax)) of the settler's map (m), as the Planner's ``bounds_xy``."""
    lk = settler.lookup
    return ((float(lk.bounds_min[0]), float(lk.bounds_min[1])),
            (float(lk.bounds_max[0]), float(lk.bounds_max[1])))


def _tools(settler: Settler, modes: int, single_mode: str, motion_config: MotionConfig | None,
           cost_grid: ModeCostGrid | None) -> tuple[StateValidity, MotionChecker]:
    return (StateValidity(settler, modes, single_mode=single_mode),
            MotionChecker(settler, modes, motion_config, single_mode=single_mode, cost_grid=cost_grid))


def prepare_map_layers(settler: Settler, modes: int = DEFAULT_MODES,
                       single_mode: str = DEFAULT_SINGLE_MODE,
                       motion_config: MotionConfig | None = None,
                       cost_grid: ModeCostGrid | None = None) -> tuple[LayersReport, TraversabilityGraph | None]:
    """Load (or build and store) the map's stand layer and lattice graph for these options.

    Args:
        settler: The map's Settler (no keep-outs).
        modes, single_mode: The plans' mode options (``Planner.plan``).
        motion_config: The plans' motion discretisation (the Planner's; default ``MotionConfig()``).
        cost_grid: The learned mode-cost grid of the plans (``Planner.cost_grid``); None: fixed.

    Returns:
        (the report, the graph; None for a map without a cache folder: nothing to store it in,
        the lattice fallback then builds one per Planner when it is first needed).
    """
    t0 = time.perf_counter()
    stand_layer_for(settler)
    t1 = time.perf_counter()
    validity, checker = _tools(settler, modes, single_mode, motion_config, cost_grid)
    path = graph_path(settler, checker)
    stored = path is not None and path.is_file()
    stamp = path.stat().st_mtime_ns if stored and path is not None else None
    graph = map_graph(validity, checker, map_bounds(settler), LatticeConfig().graph)
    t2 = time.perf_counter()
    was_stored = stored and path is not None and path.stat().st_mtime_ns == stamp
    size = path.stat().st_size if path is not None and path.is_file() else None
    return (LayersReport(t1 - t0, t2 - t1, was_stored,
                         None if graph is None else graph.node_count,
                         None if graph is None else graph.edge_count, size), graph)


def hold_map_graph(planner: Any, modes: int = DEFAULT_MODES, single_mode: str = DEFAULT_SINGLE_MODE,
                   mode_costs: Any = None, build: bool = True) -> LayersReport | None:
    """Make ``planner`` (a ``Planner``) hold its map's stored lattice graph for plans with these
    options (``prepare_map_layers``; loaded from the map's folder, built there if missing), so
    no plan builds it. A map without a cache folder: nothing is held (see above). With
    ``build`` False, only a graph already stored is held (None when there is none)."""
    cost_grid = None if mode_costs is None else planner.cost_grid(mode_costs)
    if not build:
        _, checker = _tools(planner.settler, modes, single_mode, planner.motion_config, cost_grid)
        path = graph_path(planner.settler, checker)
        if path is None or not path.is_file():
            return None
    report, graph = prepare_map_layers(planner.settler, modes, single_mode, planner.motion_config, cost_grid)
    if graph is not None:
        _, checker = _tools(planner.settler, modes, single_mode, planner.motion_config, cost_grid)
        planner.lattice_graphs.hold(checker, planner.bounds_xy, graph)
    return report
