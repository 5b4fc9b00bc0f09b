"""Lattice seeds: a path found on the traversability grid, to warm-start a sampling planner.

Among walls and faces the rover cannot climb (site 3's ridges), ABIT* and RRT-Connect spend
their budget on long motions that cross a wall: on one site-3 query RRT-Connect checked 1,628
motions in 10 s, 184 valid, and found no solution, while the 0.5 m grid of ``traversability``
connects start and goal. This module searches that grid instead: the graph is built over the query's bounding box
(plus a margin; the whole map if that fails), Dijkstra runs over drive edges weighted by
length and mode (``MotionChecker.weights``, as the planner's cost) and
turn edges with a small cost, and the node path is shortcut greedily with valid motions.

The start and goal join the grid by direct motions to nodes within ``attach_radius_m``.
When none is valid (a rover wedged between faces after backing off a snag: on site 2 every
motion out of its pose but one heading climbed a face, and no grid node within 1.5 m was
reachable), a fan of straight motions along ``fan_headings`` headings and ``fan_lengths_m``
lengths is tried, and the grid is joined from the ends of the valid ones (``fan_states``).
``Planner.plan(..., warm_start=...)`` re-checks every motion of the seed with its own
checker, so a seed can never make a plan invalid. ``Planner.plan(..., lattice_fallback=True)``
uses it when a leg finds no solution in its time (missions on the survey map, the API).

Frames: G, metres, radians.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from server.autonomy.mode_policy import DEFAULT_SINGLE_MODE, ModePolicy
from server.autonomy.planner.lattice_store import map_graph
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.traversability import (
    GraphConfig,
    TraversabilityGraph,
    build_traversability_graph,
    patch_for_keep_outs,
)
from server.autonomy.transforms import wrap_angle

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
        fan_lengths_m: Lengths of the fan's straight motions, tried when no node attaches
            directly (m); empty: no fan.
        fan_headings: Headings of the fan, evenly spaced from the state's own yaw (so
            straight ahead and straight back are among them).
        fan_max_ends: Valid fan ends joined to the grid at most (longest first).
    """

    graph: GraphConfig = GraphConfig(spacing_m=0.5, yaws=8, margin_m=0.6)
    box_margin_m: float = 8.0
    turn_cost_m: float = 0.1
    attach_radius_m: float = 0.75
    fan_lengths_m: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0, 1.5)
    fan_headings: int = 32
    fan_max_ends: int = 24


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


def edge_costs(graph: TraversabilityGraph, weights: np.ndarray,
               turn_cost_m: float) -> sparse.csr_matrix:
    """The graph's adjacency with each edge's cost: drives by length times the mean mode
    weight of their ends, turns ``turn_cost_m``.

    Args:
        graph: The traversability graph.
        weights: (N,) cost weight of a metre at each node in its mode
            (``MotionChecker.weights``: 1 passive and the active factor, or learned).
        turn_cost_m: Cost of one heading step on the spot (m-equivalent).

    Returns:
        (N, N) sparse matrix of edge costs (m-equivalent).
    """
    a = graph.adjacency.tocoo()
    p = graph.poses
    length = np.hypot(p[a.col, 0] - p[a.row, 0], p[a.col, 1] - p[a.row, 1])
    w = np.asarray(weights, dtype=float)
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
            to_graph: bool, allowed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nodes near ``state`` joined to it by a valid motion (state -> node, or node -> state
    when ``to_graph`` is False), and those motions' costs; with ``allowed`` ((N,) bool), only
    among those nodes (a goal joins only nodes the search reached: the others cannot end a
    path, and checking their motions was most of a failed search's time)."""
    d = np.hypot(graph.poses[:, 0] - state[0], graph.poses[:, 1] - state[1])
    near = np.flatnonzero((d <= radius_m) if allowed is None else (d <= radius_m) & allowed)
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


def fan_states(checker: MotionChecker, state: State, config: LatticeConfig,
               outward: bool, arrive: bool = False) -> list[tuple[State, float]]:
    """States one straight motion from ``state`` (``outward``) or to it, with its cost.

    Outward: ends ``state`` + L (cos a, sin a) at yaw a, reached by turning to a and driving
    straight (no final turn). Inward: starts ``state`` - L (cos a, sin a) at yaw a, which
    drive straight to ``state`` and then turn to its yaw, or (``arrive``) stop there at yaw
    a (for a goal whose yaw is free: no turn at the goal). Headings a run from ``state``'s yaw
    in ``fan_headings`` steps, lengths L over ``fan_lengths_m``. Only motions the checker
    accepts are kept, longest first (the farther out of a pocket, the better it attaches),
    at most ``fan_max_ends``.

    Args:
        checker: The plan's motion checker.
        state: (x, y, yaw) in G (m, m, rad).
        config: Fan settings.
        outward: True for motions out of ``state`` (a start), False into it (a goal).
        arrive: Inward motions end at yaw a, not at ``state``'s yaw.
    """
    x, y, yaw = state
    cands: list[State] = []
    for length in sorted(config.fan_lengths_m, reverse=True):
        for k in range(config.fan_headings):
            a = float(wrap_angle(yaw + 2.0 * np.pi * k / config.fan_headings))
            sign = 1.0 if outward else -1.0
            cands.append((x + sign * length * np.cos(a), y + sign * length * np.sin(a), a))
    if not cands:
        return []
    there = np.asarray(cands, dtype=float)
    here = np.tile(np.asarray(state, dtype=float), (len(cands), 1))
    if arrive and not outward:
        here[:, 2] = there[:, 2]
    ok = checker.check_batch(here, there) if outward else checker.check_batch(there, here)
    out: list[tuple[State, float]] = []
    for c in (c for c, v in zip(cands, ok.tolist(), strict=True) if v):
        end = (x, y, c[2]) if arrive else state
        valid, cost = checker.evaluate(state, c) if outward else checker.evaluate(c, end)
        if valid:
            out.append((c, cost))
        if len(out) >= config.fan_max_ends:
            break
    return out


Joins = tuple[np.ndarray, np.ndarray, list[State | None]]
"""Nodes joined to a state, the cheapest join cost of each, and the fan state each join
goes through (None: a direct motion)."""


def _join(graph: TraversabilityGraph, checker: MotionChecker, state: State,
          config: LatticeConfig, to_graph: bool, how: str, allowed: np.ndarray | None = None) -> Joins:
    """Nodes joined to ``state`` by direct motions (``how`` "direct"), or through the fan's
    ends (``fan_states``; "fan", or "arrive" for a goal reached at the fan's headings);
    ``allowed``: as ``_attach``."""
    if how == "direct":
        nodes, costs = _attach(graph, checker, state, config.attach_radius_m, to_graph, allowed)
        return nodes, costs, [None] * int(nodes.size)
    out: Joins = (np.zeros(0, dtype=np.int64), np.zeros(0), [])
    if allowed is not None and not allowed[np.hypot(graph.poses[:, 0] - state[0], graph.poses[:, 1] - state[1])
                                        <= max(config.fan_lengths_m, default=0.0) + config.attach_radius_m].any():
        return out  # no reached node lies within any fan end's reach
    for via, fan_cost in fan_states(checker, state, config, outward=to_graph,
                                    arrive=how == "arrive"):
        n_via, c_via = _attach(graph, checker, via, config.attach_radius_m, to_graph, allowed)
        out = _merge(out, (n_via, c_via + fan_cost, [via] * int(n_via.size)))
    return out


def join_start(graph: TraversabilityGraph, checker: MotionChecker, start: State,
               config: LatticeConfig) -> np.ndarray:
    """Nodes a valid motion joins ``start`` to: direct motions, else through the fan."""
    nodes = _join(graph, checker, start, config, to_graph=True, how="direct")[0]
    return nodes if nodes.size else _join(graph, checker, start, config, to_graph=True, how="fan")[0]


def search(graph: TraversabilityGraph, validity: StateValidity, checker: MotionChecker,
           start: State, goal: State, config: LatticeConfig, active: np.ndarray,
           goal_yaws: Sequence[float] = ()) -> list[State] | None:
    """Cheapest lattice path start -> goal on a built graph, shortcut; None if none.

    The start joins the grid by direct motions; if no goal is reached that way (nothing
    joins, or only nodes of a dead end: a rover wedged in a pocket), through the fan too.
    The goal is tried at its own yaw (joined directly, then through the fan), then, if
    ``goal_yaws`` are given (a free yaw), at each of them in order (joined directly), and
    last at whatever heading a fan motion arrives with; the chain ends at the first goal
    pose a grid path reaches.

    Args:
        graph: The traversability graph.
        validity, checker: The plan's state validity and motion checker.
        start, goal: (x, y, yaw) in G (m, m, rad).
        config: Search settings.
        active: (N,) bool, node driven in active suspension (``LatticeGraphs.active``).
        goal_yaws: Other yaws the goal may be reached at (rad), for a goal whose yaw is
            free (the navigator only needs to get there).
    """
    if graph.node_count == 0:
        return None
    x, y = graph.poses[:, 0], graph.poses[:, 1]
    weights = checker.weights(checker.driven_modes(active.astype(np.int8), x, y), x, y)
    costs = edge_costs(graph, weights, config.turn_cost_m)
    goals: list[tuple[State, str]] = [(goal, "direct"), (goal, "fan")]
    goals += [((goal[0], goal[1], float(a)), "direct") for a in goal_yaws]
    if goal_yaws:
        goals.append((goal, "arrive"))
    direct = _join(graph, checker, start, config, to_graph=True, how="direct")
    for fan in (False, True):
        src = direct if not fan else _merge(direct, _join(graph, checker, start, config, True, "fan"))
        if src[0].size == 0 or (fan and len(src[0]) == len(direct[0])):
            continue  # nothing joins (or the fan added nothing to the direct try)
        chain = _route(graph, checker, costs, src, goals, config, start)
        if chain is not None:
            return chain
    return None


def _merge(a: Joins, b: Joins) -> Joins:
    """The union of two joins, keeping the cheaper join of a node in both."""
    best: dict[int, tuple[float, State | None]] = {}
    for nodes, costs, vias in (a, b):
        for n, c, v in zip(nodes.tolist(), costs.tolist(), vias, strict=True):
            if n not in best or c < best[n][0]:
                best[n] = (c, v)
    keys = sorted(best)
    return (np.asarray(keys, dtype=np.int64), np.asarray([best[k][0] for k in keys], dtype=float),
            [best[k][1] for k in keys])


def _route(graph: TraversabilityGraph, checker: MotionChecker, costs: sparse.csr_matrix,
           src: Joins, goals: list[tuple[State, str]], config: LatticeConfig,
           start: State) -> list[State] | None:
    """Dijkstra from the start's joins; the chain to the first of ``goals`` (pose, how it
    joins) that it reaches, shortcut; None if none. A goal joins only nodes the search
    reached (the same chain as joining all: an unreached node's total is infinite)."""
    p = graph.poses
    n = graph.node_count
    nodes, join_cost, vias = src
    # One virtual source joined to the start's nodes by their join costs.
    src_row = sparse.csr_matrix((join_cost + 1e-9, (np.zeros(nodes.size, dtype=np.int64), nodes)),
                                shape=(1, n + 1))
    full = sparse.vstack([sparse.hstack([costs, sparse.csr_matrix((n, 1))]), src_row]).tocsr()
    dist, pred = csgraph.dijkstra(full, directed=True, indices=n, return_predecessors=True)
    reached = np.isfinite(dist[:n])
    for target, how in goals:
        dst, dst_cost, dst_via = _join(graph, checker, target, config, to_graph=False, how=how,
                                       allowed=reached)
        if dst.size == 0:
            continue
        total = dist[dst] + dst_cost
        if not np.isfinite(total).any():
            continue
        end = int(np.argmin(total))
        path = [int(dst[end])]
        while pred[path[-1]] != n:
            path.append(int(pred[path[-1]]))
        first_via = vias[int(np.flatnonzero(nodes == path[-1])[0])]
        states: list[State] = [start] + ([first_via] if first_via is not None else [])
        states += [(float(p[m, 0]), float(p[m, 1]), float(p[m, 2])) for m in reversed(path)]
        last_via = dst_via[end]
        if last_via is not None and how == "arrive":
            target = (target[0], target[1], last_via[2])
        states += ([last_via] if last_via is not None else []) + [target]
        return shortcut(states, checker)
    return None


class LatticeGraphs:
    """Traversability graphs kept for later seeds on the same map (a Planner holds one).

    Building a graph costs seconds (the whole 40 m survey map: about 20 s); a mission asks
    for seeds again and again on the same map (replans, sub-goals), so a graph whose box
    holds the new query's box is reused. Graphs are keyed by what they were checked under:
    the settler (map), the mode policy and the motion resolutions. Graphs are built on the
    map without keep-outs; a plan with keep-outs gets one patched for them (``patched``).

    With ``bounds_xy`` (the map's) and a map that has a cache folder, the first graph asked
    for is the whole map's, loaded from (or built once and saved to) that folder
    (``lattice_store.map_graph``): it holds every later query's box.

    Args:
        max_graphs: Graphs kept (oldest dropped first).
        bounds_xy: ((xmin, ymin), (xmax, ymax)) of the map (m); None: graphs per query box only.
    """

    def __init__(self, max_graphs: int = 2, bounds_xy: Bounds | None = None) -> None:
        self.max_graphs = int(max_graphs)
        self.bounds_xy = bounds_xy
        self._no_store: set[tuple[object, GraphConfig]] = set()
        self.loaded = 0
        self._graphs: list[tuple[object, Bounds, TraversabilityGraph]] = []
        self._active: dict[int, np.ndarray] = {}
        self._patched: tuple[TraversabilityGraph, object, TraversabilityGraph] | None = None
        self.built = 0
        self.patches = 0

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
        if (key, config) not in self._no_store:  # a map with a cache folder: its whole graph
            whole = map_graph(validity, checker, self.bounds_xy or box, config) if self.bounds_xy else None
            if whole is not None:
                self._graphs.append((key, self.bounds_xy, whole))  # type: ignore[arg-type]
                del self._graphs[:-self.max_graphs]
                self.loaded += 1
                return whole
            self._no_store.add((key, config))
        graph = build_traversability_graph(validity, checker, box, config)
        self.built += 1
        self._graphs.append((key, box, graph))
        del self._graphs[:-self.max_graphs]
        kept = {id(g) for _, _, g in self._graphs}
        if self._patched is not None:
            kept.add(id(self._patched[2]))
        self._active = {i: a for i, a in self._active.items() if i in kept}
        return graph

    def whole(self, checker: MotionChecker) -> TraversabilityGraph | None:
        """The kept graph over the whole map for ``checker``'s options (on its base map), if any."""
        key = graph_memory_key(checker)
        for k, b, g in self._graphs:
            if k == key and self.bounds_xy is not None and _holds(b, self.bounds_xy):
                return g
        return None

    def hold(self, checker: MotionChecker, box: Bounds, graph: TraversabilityGraph) -> None:
        """Keep ``graph`` (built over ``box`` on the base map under ``checker``'s options,
        e.g. the map's stored graph, ``map_layers.hold_map_graph``) for later seeds."""
        self._graphs.append((graph_memory_key(checker), box, graph))
        del self._graphs[:-self.max_graphs]
        self.loaded += 1

    def patched(self, graph: TraversabilityGraph, validity: StateValidity,
                checker: MotionChecker) -> TraversabilityGraph:
        """A kept graph patched for the keep-outs of ``checker``'s Settler
        (``patch_for_keep_outs``), kept while those keep-outs are asked for."""
        key = (checker.settler.keep_outs, checker.policy, checker.config)
        held = self._patched
        if held is None or held[0] is not graph or held[1] != key:
            held = self._patched = (graph, key, patch_for_keep_outs(graph, validity, checker))
            self.patches += 1
        return held[2]

    def active(self, graph: TraversabilityGraph, validity: StateValidity) -> np.ndarray:
        """(N,) bool, each node of a kept graph driven in active suspension: the graph's own
        (its builder, the store and the keep-out patch set it), else settled once."""
        if graph.active is not None:
            return graph.active
        hit = self._active.get(id(graph))
        if hit is None:
            p = graph.poses
            _, hit = validity.verdicts_and_modes(p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy())
            self._active[id(graph)] = hit
        return hit


def graph_memory_key(checker: MotionChecker) -> object:
    """What a kept graph was checked under: the base map (its Settler), the mode policy, the
    motion resolutions and the mode weights (learned costs change the driven modes)."""
    grid = checker.cost_grid  # a learned grid is built once per Planner and model: its identity
    costs = grid.weights.tobytes() if grid.classes is None else id(grid)
    return (id(checker.settler.base), checker.policy, checker.config, costs)


def _on_base(validity: StateValidity, checker: MotionChecker) -> tuple[StateValidity, MotionChecker]:
    """The plan's validity and checker on its Settler's base map (no keep-outs)."""
    both = checker.policy is ModePolicy.BOTH
    modes, single = (2, DEFAULT_SINGLE_MODE) if both else (1, checker.policy.value)
    base = checker.settler.base
    return (StateValidity(base, modes, single_mode=single),
            MotionChecker(base, modes, checker.config, single_mode=single))


def _holds(outer: Bounds, inner: Bounds) -> bool:
    (ox0, oy0), (ox1, oy1) = outer
    (ix0, iy0), (ix1, iy1) = inner
    return ox0 <= ix0 and oy0 <= iy0 and ox1 >= ix1 and oy1 >= iy1


def lattice_seed(validity: StateValidity, checker: MotionChecker, start: State, goal: State,
                 bounds_xy: Bounds, config: LatticeConfig | None = None,
                 graphs: LatticeGraphs | None = None, free_goal_yaw: bool = False,
                 goal_yaw_steps: int = 24) -> list[State] | None:
    """A valid state chain start -> goal found on the traversability grid, or None.

    Searches the query's bounding box (grown by ``box_margin_m``) first, then the whole map.
    Every motion of the chain is a graph edge, an attachment or a shortcut, each checked by
    ``checker``. The chain ends at ``goal``, or with ``free_goal_yaw`` maybe at the goal's
    (x, y) with another settleable yaw (the nearest to the goal's that the grid reaches):
    a goal's yaw picked for the direction of arrival may be one no motion ends in (on
    site 2 a goal at -2.31 rad joined no node, while 17 of its 20 settleable yaws did).

    Args:
        validity: State validity with the plan's settler and mode policy.
        checker: Motion checker with the plan's settler, modes and resolutions.
        start, goal: (x, y, yaw) in G.
        bounds_xy: ((xmin, ymin), (xmax, ymax)) of the map (m).
        config: Search settings.
        graphs: Graphs kept from earlier seeds on the same map (None: build afresh).
        free_goal_yaw: The goal may be reached at any settleable yaw.
        goal_yaw_steps: Yaws tried for a free goal, evenly spaced from the goal's own.
    """
    cfg = config or LatticeConfig()
    goal_yaws: list[float] = []
    if free_goal_yaw:
        offsets = 2.0 * np.pi * np.arange(1, goal_yaw_steps) / goal_yaw_steps
        offsets = np.asarray(wrap_angle(offsets), dtype=float)
        offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
        yaws = np.asarray(wrap_angle(goal[2] + offsets), dtype=float)
        ok = validity.verdicts(np.full(yaws.size, goal[0]), np.full(yaws.size, goal[1]), yaws)
        goal_yaws = [float(a) for a in yaws[ok]]
    graphs = graphs if graphs is not None else LatticeGraphs(max_graphs=1)
    boxes = [query_box(start, goal, cfg.box_margin_m, bounds_xy), bounds_xy]
    # Graphs are built on the map without keep-outs and patched for them (never rebuilt).
    settler = checker.settler
    key = graph_memory_key(checker)
    on_base = (validity, checker) if not settler.keep_outs else _on_base(validity, checker)
    searched: list[TraversabilityGraph] = []
    for box in boxes:
        (x0, y0), (x1, y1) = box
        if min(x1 - x0, y1 - y0) < 2 * cfg.graph.margin_m + 2 * cfg.graph.spacing_m:
            continue
        graph = graphs.get(key, box, *on_base, cfg.graph)
        if settler.keep_outs:
            graph = graphs.patched(graph, validity, checker)
        if any(g is graph for g in searched):
            break  # the box's graph was the whole map's (stored with the map): searched already
        searched.append(graph)
        chain = search(graph, validity, checker, start, goal, cfg, graphs.active(graph, validity),
                       goal_yaws)
        if chain is not None:
            return chain
        if box == bounds_xy:
            break
    return None
