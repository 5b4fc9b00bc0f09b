"""The nearest reachable point to a goal the rover cannot stand on, from the map's lattice graph.

A goal on unobserved or non-traversable ground, or in a keep-out, is refused
(``endpoints.settle_endpoint``: ``GoalNotTraversable``, a 422 in the API, exit 2 in the CLI)
with the reason and a point to pick instead. That point is *reachable*: a node of the map's
lattice graph (``lattice_store``; patched for the plan's keep-outs) that a chain of valid
motions joins to the start, i.e. the start joined to the grid by a direct motion (or the
lattice seed's fan of straight motions) and then graph edges, each checked by the planner's
own motion checker. It costs a breadth-first search of the held graph and the start's joins
(well under a second on a 40 m map), so it is only offered when the graph is already held
(``LatticeGraphs.whole``): the goal check never builds one. Frames: G; metres, radians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csgraph

from server.autonomy.planner.lattice_seed import LatticeConfig, LatticeGraphs, join_start
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.traversability import TraversabilityGraph

State = tuple[float, float, float]


@dataclass(frozen=True)
class Reachable:
    """A reachable pose (x, y, yaw in G) and its distance to the asked point (m)."""

    x: float
    y: float
    yaw: float
    distance_m: float

    def describe(self) -> str:
        return (f"the nearest reachable point is ({self.x:.2f}, {self.y:.2f}, yaw {self.yaw:.2f}), "
                f"{self.distance_m:.1f} m away (joined to the start by valid motions on the 0.5 m "
                "lattice grid)")


def reachable_nodes(graph: TraversabilityGraph, checker: MotionChecker, start: State,
                    config: LatticeConfig | None = None) -> np.ndarray:
    """(N,) bool: the graph's nodes a chain of valid motions joins to ``start``."""
    cfg = config or LatticeConfig()
    seeds = join_start(graph, checker, start, cfg)
    out = np.zeros(graph.node_count, dtype=bool)
    for s in seeds.tolist():
        if not out[s]:
            out[csgraph.breadth_first_order(graph.adjacency, int(s), directed=True,
                                            return_predecessors=False)] = True
    return out


def nearest_reachable(graph: TraversabilityGraph, checker: MotionChecker, start: State,
                      x: float, y: float, config: LatticeConfig | None = None) -> Reachable | None:
    """The reachable node nearest to (x, y), or None when the start joins no node."""
    reach = np.flatnonzero(reachable_nodes(graph, checker, start, config))
    if reach.size == 0:
        return None
    p = graph.poses[reach]
    d = np.hypot(p[:, 0] - x, p[:, 1] - y)
    k = int(np.argmin(d))
    return Reachable(float(p[k, 0]), float(p[k, 1]), float(p[k, 2]), float(d[k]))


def reach_for(graphs: LatticeGraphs, validity: StateValidity, checker: MotionChecker,
              start: State) -> Callable[[float, float], Reachable | None] | None:
    """(x, y) -> the nearest point reachable from ``start`` for a plan with this validity and
    checker: on the whole map's graph the Planner holds for the checker's options
    (``map_layers.hold_map_graph``), patched for its keep-outs when first asked; None when no
    such graph is held (the goal check then names the stand layer's nearest standable ground)."""
    graph = graphs.whole(checker)
    if graph is None:
        return None
    held: list[TraversabilityGraph] = []

    def nearest(x: float, y: float) -> Reachable | None:
        if not held:
            held.append(graphs.patched(graph, validity, checker) if checker.settler.keep_outs else graph)
        return nearest_reachable(held[0], checker, start, x, y)

    return nearest
