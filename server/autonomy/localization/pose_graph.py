"""Keyframe pose graph over a sliding window, optimised with open3d's Levenberg-Marquardt.

Nodes are keyframe poses world_from_rover (R in G); a fixed anchor at the world origin
carries the unary measurements (global-map registrations, the start-up pose) as edges to it.
Edges: odometry between consecutive keyframes, global-registration "priors", and loop
closures between revisited keyframes (marked uncertain, so open3d's line process can prune
an outlier). Information matrices are 6x6 in (rotation, translation) order.

Only the newest ``window`` keyframes are optimised. open3d's solver is dense (a 6N x 6N
system): over all keyframes of a long mission its cost grew with N^2 (56 ms at 250
keyframes, 245 ms at 500) and its memory with it, which made a mission's RSS grow with its
length. A keyframe that leaves the window is frozen at its last estimate; an edge between
a frozen and a window keyframe keeps the frozen one in the graph as a boundary node, tied to
the anchor by a stiff prior (``FROZEN_SIGMA``), so the window sees it as fixed. Edges between
frozen keyframes only are forgotten. With at most ``window`` keyframes the graph (and its
result) is the one over all keyframes.

GTSAM (iSAM2) was the first choice, but importing ``gtsam`` after ``ompl`` segfaults in this
environment (gtsam 4.3.0 with ompl 1.7.0: conflicting bundled libraries), and the planner
needs ompl in the same process; open3d is already a dependency of every layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from server.autonomy.errors import InvalidInput
from server.autonomy.localization.config import SlamConfig

ANCHOR = -1
"""Key of the fixed world-origin node (node 0 of every open3d graph built)."""
DEFAULT_WINDOW = SlamConfig.pose_graph_window_keyframes
FROZEN_SIGMA = (1e-4, 1e-4)
"""(rad, m) noise of the prior that holds a frozen boundary keyframe in place. Stiffer is
worse: at 1e-6 open3d's LM stopped early on the ill-conditioned system (0.5 m off on a
300-keyframe test chain); 1e-4 gave the all-keyframe result to 5 um."""


def _diag_info(rot_rad: float, xyz_m: float) -> np.ndarray:
    return np.diag([1.0 / rot_rad**2] * 3 + [1.0 / xyz_m**2] * 3)


_FROZEN_INFO = _diag_info(*FROZEN_SIGMA)


@dataclass(frozen=True)
class _Edge:
    """target_from_source between keys (target ANCHOR: a unary measurement of source)."""

    source: int
    target: int
    target_from_source: np.ndarray
    information: np.ndarray
    uncertain: bool


class PoseGraph:
    """Keyframe graph. Keys are consecutive ints from 0 (the anchor is internal).

    Call ``add_keyframe`` for each new keyframe (with the odometry edge from the previous
    one), optionally ``add_prior`` / ``add_prior_information`` / ``add_loop``, then
    ``optimize``.

    Args:
        window: Keyframes optimised (the newest); older ones are frozen (see module doc).
    """

    def __init__(self, window: int = DEFAULT_WINDOW) -> None:
        if int(window) < 2:
            raise InvalidInput(f"the pose-graph window must hold at least 2 keyframes, got {window}")
        self.window = int(window)
        self._poses: list[np.ndarray] = []
        self._xyz = np.zeros((0, 3))
        self._edges: list[_Edge] = []
        self._dirty = False
        self.n_keyframes = 0
        self.n_priors = 0
        self.n_loops = 0

    @property
    def first_active(self) -> int:
        """Oldest keyframe still optimised (keys below it are frozen)."""
        return max(0, self.n_keyframes - self.window)

    def _edge(self, source: int, target: int, target_from_source: np.ndarray,
              information: np.ndarray, uncertain: bool) -> None:
        info = np.asarray(information, dtype=float)
        if info.shape != (6, 6) or not np.all(np.isfinite(info)):
            raise InvalidInput("pose-graph information must be a finite 6x6 matrix")
        self._edges.append(_Edge(source, target, np.array(target_from_source, dtype=float),
                                 info, uncertain))
        self._dirty = True

    def add_keyframe(self, guess_world_from_rover: np.ndarray,
                     odom_prev_from_this: np.ndarray | None, sigma_rot_rad: float,
                     sigma_xyz_m: float) -> int:
        """Add a keyframe node; the first one is tied to the world at the guess.

        Returns:
            The keyframe's key.
        """
        k = self.n_keyframes
        if k > 0 and odom_prev_from_this is None:
            raise InvalidInput("keyframes after the first need their odometry edge")
        guess = np.array(guess_world_from_rover, dtype=float)
        self._poses.append(guess)
        if len(self._xyz) <= k:  # amortised growth of the position table
            grown = np.zeros((max(64, 2 * len(self._xyz)), 3))
            grown[: len(self._xyz)] = self._xyz
            self._xyz = grown
        self._xyz[k] = guess[:3, 3]
        info = _diag_info(sigma_rot_rad, sigma_xyz_m)
        self.n_keyframes += 1
        if k == 0:
            self._edge(k, ANCHOR, guess, info, uncertain=False)
        else:
            assert odom_prev_from_this is not None
            self._edge(k, k - 1, odom_prev_from_this, info, uncertain=False)
        self._forget_frozen()
        return k

    def add_prior(self, key: int, world_from_rover: np.ndarray, sigma_rot_rad: float,
                  sigma_xyz_m: float) -> None:
        """A global-registration measurement of keyframe ``key`` (diagonal noise)."""
        self.add_prior_information(key, world_from_rover, _diag_info(sigma_rot_rad, sigma_xyz_m))

    def add_prior_information(self, key: int, world_from_rover: np.ndarray,
                              information: np.ndarray) -> None:
        """A global-registration measurement with a full 6x6 information matrix."""
        self._check(key)
        self.n_priors += 1
        if key >= self.first_active:  # a frozen keyframe no longer moves
            self._edge(key, ANCHOR, world_from_rover, information, uncertain=False)

    def add_loop(self, key_a: int, key_b: int, a_from_b: np.ndarray, sigma_rot_rad: float,
                 sigma_xyz_m: float) -> None:
        """A loop closure: keyframe b measured in keyframe a's frame (prunable)."""
        self._check(key_a)
        self._check(key_b)
        self.n_loops += 1
        if max(key_a, key_b) >= self.first_active:
            self._edge(key_b, key_a, a_from_b, _diag_info(sigma_rot_rad, sigma_xyz_m),
                       uncertain=True)

    def _forget_frozen(self) -> None:
        lo = self.first_active
        if any(e.source < lo and e.target < lo for e in self._edges):
            self._edges = [e for e in self._edges if e.source >= lo or e.target >= lo]

    def optimize(self) -> None:
        """Re-optimise the window's keyframes (the anchor and frozen keyframes stay fixed)."""
        if not self._dirty:
            return
        reg = o3d.pipelines.registration
        lo = self.first_active
        keys = sorted({k for e in self._edges for k in (e.source, e.target) if k != ANCHOR})
        node_of = {ANCHOR: 0} | {k: i + 1 for i, k in enumerate(keys)}
        graph = reg.PoseGraph()
        graph.nodes.append(reg.PoseGraphNode(np.eye(4)))
        for k in keys:
            graph.nodes.append(reg.PoseGraphNode(self._poses[k]))
        for e in self._edges:
            graph.edges.append(reg.PoseGraphEdge(node_of[e.source], node_of[e.target],
                                                 e.target_from_source, e.information,
                                                 uncertain=e.uncertain))
        for k in keys:
            if k < lo:  # a frozen boundary keyframe
                graph.edges.append(reg.PoseGraphEdge(node_of[k], 0, self._poses[k],
                                                     _FROZEN_INFO, uncertain=False))
        option = reg.GlobalOptimizationOption(max_correspondence_distance=0.5,
                                              edge_prune_threshold=0.25,
                                              preference_loop_closure=1.0,
                                              reference_node=0)
        with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
            reg.global_optimization(graph, reg.GlobalOptimizationLevenbergMarquardt(),
                                    reg.GlobalOptimizationConvergenceCriteria(), option)
        for k in keys:
            if k >= lo:
                pose = np.asarray(graph.nodes[node_of[k]].pose, dtype=float).copy()
                self._poses[k] = pose
                self._xyz[k] = pose[:3, 3]
        # The line process drops outlier loop closures from the graph: forget them too.
        kept = {(int(e.source_node_id), int(e.target_node_id)) for e in graph.edges
                if e.uncertain}
        self._edges = [e for e in self._edges if not e.uncertain
                       or (node_of[e.source], node_of[e.target]) in kept]
        self._dirty = False

    def pose(self, key: int) -> np.ndarray:
        """Latest estimate (4, 4) world_from_rover of a keyframe."""
        self._check(key)
        return self._poses[key].copy()

    def poses(self) -> list[np.ndarray]:
        return [self.pose(k) for k in range(self.n_keyframes)]

    def positions(self) -> np.ndarray:
        """(N, 3) latest keyframe positions in G (m), oldest first (a read-only view)."""
        view = self._xyz[: self.n_keyframes]
        view.flags.writeable = False
        return view

    def _check(self, key: int) -> None:
        if not 0 <= key < self.n_keyframes:
            raise InvalidInput(f"pose-graph key {key} does not exist (have {self.n_keyframes})")
