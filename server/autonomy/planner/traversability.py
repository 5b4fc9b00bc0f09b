"""Coarse traversability graph: which settled poses are connected by valid motions.

An independent feasibility check for benchmark queries (it does not use any OMPL planner):
nodes are poses on a square grid (``spacing_m``, default 0.5 m) times ``yaws`` headings
(default 8, i.e. 45 degrees apart) that settle under the planner's own rules
(``StateValidity``); directed edges are the motions the rover can drive between them under
the planner's own ``MotionChecker`` rules:

- drive: from node (i, j, k) one grid step along its own heading k (to (i+1, j) for yaw 0,
  (i+1, j+1) for yaw 45 degrees, ...), a straight motion without turns;
- turn: from (i, j, k) to (i, j, k +- 1), a turn on the spot by one heading step.

A graph path is a sequence of motions the planner's checker accepts, so a goal reachable
from a start in this graph is a query the planner can solve (the converse need not hold:
the grid is coarse).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from server.autonomy.errors import InvalidInput
from server.autonomy.keep_out_grid import keep_out_zone
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.transforms import wrap_angle


@dataclass(frozen=True)
class GraphConfig:
    """Grid of the traversability graph.

    Attributes:
        spacing_m: Grid spacing in x and y (m).
        yaws: Headings per cell, evenly spaced from yaw 0; must be 4 or 8 so that a drive
            along every heading lands on a grid node.
        margin_m: Distance of the outermost grid nodes from the map's edge (m).
    """

    spacing_m: float = 0.5
    yaws: int = 8
    margin_m: float = 1.0


@dataclass
class TraversabilityGraph:
    """The settled grid poses and the valid motions between them.

    Attributes:
        poses: (N, 3) node poses (x, y, yaw) in G (m, m, rad); only poses that settle.
        adjacency: (N, N) sparse directed graph; entry (a, b) is set when the motion
            a -> b is valid.
        config: The grid it was built on.
        active: (N,) bool, each node driven in active suspension under the mode policy it
            was checked under (set by the builders; None: not known, settle the nodes).
    """

    poses: np.ndarray
    adjacency: sparse.csr_matrix
    config: GraphConfig
    active: np.ndarray | None = None

    @property
    def node_count(self) -> int:
        return int(self.poses.shape[0])

    @property
    def edge_count(self) -> int:
        return int(self.adjacency.nnz)

    def reachable_from(self, node: int) -> np.ndarray:
        """Indices of the nodes reachable from ``node`` (itself included), sorted."""
        order = csgraph.breadth_first_order(self.adjacency, int(node), directed=True,
                                            return_predecessors=False)
        return np.sort(np.asarray(order))

    def path(self, a: int, b: int) -> list[int] | None:
        """A node sequence a -> ... -> b along valid motions, or None if b is unreachable."""
        _, pred = csgraph.breadth_first_order(self.adjacency, int(a), directed=True,
                                              return_predecessors=True)
        if a != b and pred[b] < 0:
            return None
        out = [int(b)]
        while out[-1] != a:
            out.append(int(pred[out[-1]]))
        return out[::-1]


def _grid_steps(yaws: int) -> np.ndarray:
    """(yaws, 2) integer grid step (di, dj) of a drive along each heading (4 or 8 headings)."""
    ang = np.arange(yaws) * (2 * np.pi / yaws)
    unit = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return np.clip(np.rint(unit * 1.5), -1, 1).astype(int)


def build_traversability_graph(
    validity: StateValidity,
    checker: MotionChecker,
    bounds_xy: tuple[tuple[float, float], tuple[float, float]],
    config: GraphConfig | None = None,
) -> TraversabilityGraph:
    """Settle the grid poses and check every drive and turn edge between settled ones.

    Args:
        validity: The planner's state validity (same settler and modes).
        checker: The planner's motion checker (same settler, modes and resolutions).
        bounds_xy: ((xmin, ymin), (xmax, ymax)) of the map (m).
        config: Grid settings.

    Raises:
        InvalidInput: a bad grid (spacing, yaw count) or a map smaller than the margins.
    """
    cfg = config or GraphConfig()
    if cfg.yaws not in (4, 8):
        raise InvalidInput(f"traversability graph yaws must be 4 or 8, got {cfg.yaws}")
    if not (np.isfinite(cfg.spacing_m) and cfg.spacing_m > 0):
        raise InvalidInput(f"traversability graph spacing_m must be > 0, got {cfg.spacing_m}")
    (x0, y0), (x1, y1) = bounds_xy
    xs = np.arange(x0 + cfg.margin_m, x1 - cfg.margin_m + 1e-9, cfg.spacing_m)
    ys = np.arange(y0 + cfg.margin_m, y1 - cfg.margin_m + 1e-9, cfg.spacing_m)
    if xs.size < 2 or ys.size < 2:
        raise InvalidInput(f"map {bounds_xy} is too small for a {cfg.spacing_m} m grid with "
                           f"{cfg.margin_m} m margins")
    nx, ny, nk = xs.size, ys.size, cfg.yaws
    yaw_values = np.arange(nk) * (2 * np.pi / nk)
    yaw_values = np.asarray(wrap_angle(yaw_values), dtype=float)  # [-pi, pi), as OMPL holds SO(2)
    gi, gj, gk = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nk), indexing="ij"))
    ok = np.zeros(gi.size, dtype=bool)
    act = np.zeros(gi.size, dtype=bool)
    chunk = 20_000
    for s in range(0, gi.size, chunk):
        sl = slice(s, s + chunk)
        ok[sl], act[sl] = validity.verdicts_and_modes(xs[gi[sl]], ys[gj[sl]], yaw_values[gk[sl]])
    node_of = np.full(gi.size, -1, dtype=np.int64)
    node_of[ok] = np.arange(int(ok.sum()))
    flat = np.flatnonzero(ok)
    i, j, k = gi[flat], gj[flat], gk[flat]

    def index(ii: np.ndarray, jj: np.ndarray, kk: np.ndarray) -> np.ndarray:
        inside = (ii >= 0) & (ii < nx) & (jj >= 0) & (jj < ny)
        out = np.full(ii.shape, -1, dtype=np.int64)
        out[inside] = node_of[(ii[inside] * ny + jj[inside]) * nk + kk[inside]]
        return out

    steps = _grid_steps(nk)
    targets = [
        index(i + steps[k, 0], j + steps[k, 1], k),  # drive one step along the heading
        index(i, j, (k + 1) % nk),  # turn left one heading step
        index(i, j, (k - 1) % nk),  # turn right one heading step
    ]
    src_all, dst_all = [], []
    poses = np.stack([xs[i], ys[j], yaw_values[k]], axis=1)
    for dst in targets:
        src = np.flatnonzero(dst >= 0)
        dst = dst[src]
        valid = checker.check_batch(poses[src], poses[dst])
        src_all.append(src[valid])
        dst_all.append(dst[valid])
    src_v, dst_v = np.concatenate(src_all), np.concatenate(dst_all)
    n = poses.shape[0]
    adjacency = sparse.csr_matrix((np.ones(src_v.size, dtype=np.int8), (src_v, dst_v)), shape=(n, n))
    return TraversabilityGraph(poses, adjacency, cfg, act[flat])


def patch_for_keep_outs(graph: TraversabilityGraph, validity: StateValidity,
                        checker: MotionChecker) -> TraversabilityGraph:
    """A graph built on the base map, checked again near the keep-outs of ``checker``'s
    Settler (``Settler.with_keep_outs``): the nodes in their zone (``keep_out_zone``) are
    settled again (their modes updated) and the edges with an end within reach of it
    re-checked; a node that no longer settles loses its edges. Nothing is added (a pillar only blocks here), so the
    result is the base graph minus what the keep-outs block, at the cost of the zone only.

    Args:
        graph: The graph on the base map (same grid, mode policy and motion resolutions).
        validity, checker: The plan's state validity and motion checker, on the keep-out Settler.
    """
    settler = checker.settler
    p = graph.poses
    if not settler.keep_outs or graph.node_count == 0:
        return graph
    reach = settler.spec.wheel_radius_m + 1.5 * graph.config.spacing_m  # overhang probes, edge length
    near = keep_out_zone(settler, p[:, 0], p[:, 1], extra_m=reach)
    if not near.any():
        return graph  # its nodes' modes too: no node settles differently
    idx = np.flatnonzero(keep_out_zone(settler, p[:, 0], p[:, 1]))
    alive = np.ones(graph.node_count, dtype=bool)
    active = None if graph.active is None else graph.active.copy()
    if idx.size:
        alive[idx], act = validity.verdicts_and_modes(p[idx, 0].copy(), p[idx, 1].copy(), p[idx, 2].copy())
        if active is not None:
            active[idx] = act  # outside the zone a node settles as on the base map
    a = graph.adjacency.tocoo()
    keep = alive[a.row] & alive[a.col]
    todo = np.flatnonzero(keep & (near[a.row] | near[a.col]))
    if todo.size:
        keep[todo] = checker.check_batch(p[a.row[todo]], p[a.col[todo]])
    adjacency = sparse.csr_matrix((a.data[keep], (a.row[keep], a.col[keep])), shape=a.shape)
    return TraversabilityGraph(p, adjacency, graph.config, active)
