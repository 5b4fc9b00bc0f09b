"""Lattice seeds: a path found on the traversability grid, to warm-start a sampling planner.

Among walls and faces the rover cannot climb (site 3's ridges), ABIT* and RRT-Connect spend
their budget on long motions that cross a wall: on one site-3 query RRT-Connect checked 1,628
motions in 10 s, 184 valid, and found no solution, while the 0.5 m grid of ``traversability``
connects start and goal. This module searches that grid instead: the graph is built over the query's bounding box
(plus a margin; the whole map if that fails), Dijkstra runs over drive edges weighted by
length and mode (``RoverSpec.active_suspension_cost_weight``, as the planner's cost) and
turn edges with a small cost, and the node path is shortcut greedily with valid motions.
``Planner.plan(..., warm_start=...)`` re-checks every motion of the seed with its own
checker, so a seed can never make a plan invalid. ``Planner.plan(..., lattice_fallback=True)``
uses it when a leg finds no solution in its time (missions on the survey map, the API).

Frames: G, metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.traversability import (
    GraphConfig,
    TraversabilityGraph,
    build_traversability_graph,
)

State = tuple[float, float, float]
Bounds = tuple[tuple[float, float], tuple[float, float]]


@dataclass(frozen=True)
class LatticeConfig:
    """Settings of the lattice search.

    Attributes:
        graph: The grid (spacing, headings); its margin is the map-edge margin.
        box_margin_m: The graph first covers the start-goal bounding box grown by this (m).
        turn_cost_m: Cost of one heading step on the spot (m-equivalent).
        attach_radius_m: Grid nodes this close to the start or goal may be joined to it.
    """

    graph: GraphConfig = GraphConfig(spacing_m=0.5, yaws=8, margin_m=0.6)
    box_margin_m: float = 8.0
    turn_cost_m: float = 0.1
    attach_radius_m: float = 0.75


def query_box(start: State, goal: State, margin_m: float, bounds_xy: Bounds) -> Bounds:
    """The start-goal bounding box grown by ``margin_m`` (m), clipped to ``bounds_xy``.

    Args:
        start, goal: (x, y, yaw) in G (m, m, rad).
        margin_m: Growth on every side (m).
        bounds_xy: ((xmin, ymin), (xmax, ymax)) of the map in G (m).
    """
    (bx0, by0), (bx1, by1) = bounds_xy
    lo = (max(bx0, min(start[0], goal[0]) - margin_m), max(by0, min(start[1], goal[1]) - margin_m))
    hi = (min(bx1, max(start[0], goal[0]) + margin_m), min(by1, max(start[1], goal[1]) + margin_m))
    return lo, hi


def edge_costs(graph: TraversabilityGraph, active: np.ndarray, active_weight: float,
               turn_cost_m: float) -> sparse.csr_matrix:
    """The graph's adjacency with each edge's cost: drives by length times the mean mode
    weight of their ends, turns ``turn_cost_m``.

    Args:
        graph: The traversability graph.
        active: (N,) bool, node driven in active suspension.
        active_weight: Cost weight of an active-suspension metre (1 for passive).
        turn_cost_m: Cost of one heading step on the spot (m-equivalent).

    Returns:
        (N, N) sparse matrix of edge costs (m-equivalent).
    """
    a = graph.adjacency.tocoo()
    p = graph.poses
    length = np.hypot(p[a.col, 0] - p[a.row, 0], p[a.col, 1] - p[a.row, 1])
    w = np.where(active, active_weight, 1.0)
    cost = np.where(length > 1e-9, length * 0.5 * (w[a.row] + w[a.col]), turn_cost_m)
    return sparse.csr_matrix((cost, (a.row, a.col)), shape=a.shape)


def shortcut(states: list[State], checker: MotionChecker, max_skip: int = 12) -> list[State]:
    """Greedy shortcutting: from each kept state, jump to the furthest of the next
    ``max_skip`` states that a valid motion reaches (the next state is taken otherwise: it
    is a graph edge; the caller re-checks the chain). Drops turn-on-the-spot states and
    the grid's 45-degree staircases.

    Args:
        states: (x, y, yaw) states in G (m, m, rad), a chain of valid motions.
        checker: The motion checker that judges a shortcut.
        max_skip: Furthest later state tried from each kept one.

    Returns:
        The kept states, first and last included.
    """
    if len(states) <= 2:
        return list(states)
    out = [states[0]]
    i = 0
    while i < len(states) - 1:
        j = i + 1
        for cand in range(min(len(states) - 1, i + max_skip), i + 1, -1):
            if checker.evaluate(states[i], states[cand])[0]:
                j = cand
                break
        out.append(states[j])
        i = j
    return out


def _attach(graph: TraversabilityGraph, checker: MotionChecker, state: State, radius_m: float,
            to_graph: bool) -> tuple[np.ndarray, np.ndarray]:
    """Nodes near ``state`` joined to it by a valid motion (state -> node, or node -> state
    when ``to_graph`` is False), and those motions' costs."""
    d = np.hypot(graph.poses[:, 0] - state[0], graph.poses[:, 1] - state[1])
    near = np.flatnonzero(d <= radius_m)
    near = near[np.argsort(d[near], kind="stable")]
    nodes, costs = [], []
    for n in near.tolist():
        node = tuple(float(v) for v in graph.poses[n])
        a, b = (state, node) if to_graph else (node, state)
        valid, cost = checker.evaluate(a, b)  # type: ignore[arg-type]
        if valid:
            nodes.append(n)
            costs.append(cost)
    return np.asarray(nodes, dtype=np.int64), np.asarray(costs, dtype=float)


def search(graph: TraversabilityGraph, validity: StateValidity, checker: MotionChecker,
           start: State, goal: State, config: LatticeConfig, active: np.ndarray) -> list[State] | None:
    """Cheapest lattice path start -> goal on a built graph, shortcut; None if none.

    Args:
        graph: The traversability graph.
        validity, checker: The plan's state validity and motion checker.
        start, goal: (x, y, yaw) in G (m, m, rad).
        config: Search settings.
        active: (N,) bool, node driven in active suspension (``LatticeGraphs.active``).
    """
    if graph.node_count == 0:
        return None
    src, src_cost = _attach(graph, checker, start, config.attach_radius_m, to_graph=True)
    dst, dst_cost = _attach(graph, checker, goal, config.attach_radius_m, to_graph=False)
    if src.size == 0 or dst.size == 0:
        return None
    p = graph.poses
    costs = edge_costs(graph, active, checker.spec.active_suspension_cost_weight, config.turn_cost_m)
    # One virtual source joined to the start's nodes by their attach costs.
    n = graph.node_count
    src_row = sparse.csr_matrix((src_cost + 1e-9, (np.zeros(src.size, dtype=np.int64), src)), shape=(1, n + 1))
    full = sparse.vstack([sparse.hstack([costs, sparse.csr_matrix((n, 1))]), src_row]).tocsr()
    dist, pred = csgraph.dijkstra(full, directed=True, indices=n, return_predecessors=True)
    total = dist[dst] + dst_cost
    if not np.isfinite(total).any():
        return None
    k = int(dst[int(np.argmin(total))])
    nodes = [k]
    while pred[nodes[-1]] != n:
        nodes.append(int(pred[nodes[-1]]))
    states = [start] + [tuple(float(v) for v in p[m]) for m in reversed(nodes)] + [goal]
    return shortcut(states, checker)  # type: ignore[arg-type]


class LatticeGraphs:
    """Traversability graphs kept for later seeds on the same map (a Planner holds one).

    Building a graph costs seconds (the whole 40 m survey map: about 20 s); a mission asks
    for seeds again and again on the same map (replans, sub-goals), so a graph whose box
    holds the new query's box is reused. Graphs are keyed by what they were checked under:
    the settler (map), the mode policy and the motion resolutions.

    Args:
        max_graphs: Graphs kept (oldest dropped first).
    """

    def __init__(self, max_graphs: int = 2) -> None:
        self.max_graphs = int(max_graphs)
        self._graphs: list[tuple[object, Bounds, TraversabilityGraph]] = []
        self._active: dict[int, np.ndarray] = {}
        self.built = 0

    def get(self, key: object, box: Bounds, validity: StateValidity, checker: MotionChecker,
            config: GraphConfig) -> TraversabilityGraph:
        """A graph for ``key`` covering ``box``: a kept one, or a new one built over ``box``.

        Args:
            key: What the graph was checked under (settler, mode policy, motion config).
            box: ((xmin, ymin), (xmax, ymax)) the graph must cover, in G (m).
            validity, checker: Used to build a new graph (same settler and policy as key).
            config: Grid settings; a kept graph must have been built with the same.
        """
        for k, b, g in self._graphs:
            if k == key and g.config == config and _holds(b, box):
                return g
        graph = build_traversability_graph(validity, checker, box, config)
        self.built += 1
        self._graphs.append((key, box, graph))
        del self._graphs[:-self.max_graphs]
        kept = {id(g) for _, _, g in self._graphs}
        self._active = {i: a for i, a in self._active.items() if i in kept}
        return graph

    def active(self, graph: TraversabilityGraph, validity: StateValidity) -> np.ndarray:
        """(N,) bool, each node of a kept graph driven in active suspension (settled once)."""
        hit = self._active.get(id(graph))
        if hit is None:
            p = graph.poses
            _, hit = validity.verdicts_and_modes(p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy())
            self._active[id(graph)] = hit
        return hit


def _holds(outer: Bounds, inner: Bounds) -> bool:
    (ox0, oy0), (ox1, oy1) = outer
    (ix0, iy0), (ix1, iy1) = inner
    return ox0 <= ix0 and oy0 <= iy0 and ox1 >= ix1 and oy1 >= iy1


def lattice_seed(validity: StateValidity, checker: MotionChecker, start: State, goal: State,
                 bounds_xy: Bounds, config: LatticeConfig | None = None,
                 graphs: LatticeGraphs | None = None) -> list[State] | None:
    """A valid state chain start -> goal found on the traversability grid, or None.

    Searches the query's bounding box (grown by ``box_margin_m``) first, then the whole map.
    Every motion of the chain is a graph edge, an attachment or a shortcut, each checked by
    ``checker``.

    Args:
        validity: State validity with the plan's settler and mode policy.
        checker: Motion checker with the plan's settler, modes and resolutions.
        start, goal: (x, y, yaw) in G.
        bounds_xy: ((xmin, ymin), (xmax, ymax)) of the map (m).
        config: Search settings.
        graphs: Graphs kept from earlier seeds on the same map (None: build afresh).
    """
    cfg = config or LatticeConfig()
    graphs = graphs if graphs is not None else LatticeGraphs(max_graphs=1)
    boxes = [query_box(start, goal, cfg.box_margin_m, bounds_xy), bounds_xy]
    key = (id(checker.settler), checker.policy, checker.config)
    for box in boxes:
        (x0, y0), (x1, y1) = box
        if min(x1 - x0, y1 - y0) < 2 * cfg.graph.margin_m + 2 * cfg.graph.spacing_m:
            continue
        graph = graphs.get(key, box, validity, checker, cfg.graph)
        chain = search(graph, validity, checker, start, goal, cfg, graphs.active(graph, validity))
        if chain is not None:
            return chain
        if box == bounds_xy:
            break
    return None
