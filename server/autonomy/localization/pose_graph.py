"""Keyframe pose graph optimised with open3d's pose-graph Levenberg-Marquardt.

Nodes are keyframe poses world_from_rover (R in G); node 0 is a fixed anchor at the world
origin, so unary measurements (global-map registrations, the start-up pose) are edges to it.
Edges: odometry between consecutive keyframes, global-registration "priors", and loop
closures between revisited keyframes (marked uncertain, so open3d's line process can prune
an outlier). Information matrices are 6x6 in (rotation, translation) order.

GTSAM (iSAM2) was the first choice, but importing ``gtsam`` after ``ompl`` segfaults in this
environment (gtsam 4.3.0 with ompl 1.7.0: conflicting bundled libraries), and the planner
needs ompl in the same process; open3d is already a dependency of every layer.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from server.autonomy.errors import InvalidInput

ANCHOR = 0
"""Index of the fixed world-origin node in the open3d graph."""


def _diag_info(rot_rad: float, xyz_m: float) -> np.ndarray:
    return np.diag([1.0 / rot_rad**2] * 3 + [1.0 / xyz_m**2] * 3)


class PoseGraph:
    """Keyframe graph. Keys are consecutive ints from 0 (the anchor is internal).

    Call ``add_keyframe`` for each new keyframe (with the odometry edge from the previous
    one), optionally ``add_prior`` / ``add_prior_information`` / ``add_loop``, then
    ``optimize``.
    """

    def __init__(self) -> None:
        self._graph = o3d.pipelines.registration.PoseGraph()
        self._graph.nodes.append(o3d.pipelines.registration.PoseGraphNode(np.eye(4)))
        self._dirty = False
        self.n_keyframes = 0
        self.n_priors = 0
        self.n_loops = 0

    def _edge(self, source: int, target: int, target_from_source: np.ndarray,
              information: np.ndarray, uncertain: bool) -> None:
        info = np.asarray(information, dtype=float)
        if info.shape != (6, 6) or not np.all(np.isfinite(info)):
            raise InvalidInput("pose-graph information must be a finite 6x6 matrix")
        self._graph.edges.append(o3d.pipelines.registration.PoseGraphEdge(
            source, target, np.asarray(target_from_source, dtype=float), info,
            uncertain=uncertain))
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
        self._graph.nodes.append(o3d.pipelines.registration.PoseGraphNode(
            np.asarray(guess_world_from_rover, dtype=float)))
        info = _diag_info(sigma_rot_rad, sigma_xyz_m)
        if k == 0:
            self._edge(k + 1, ANCHOR, guess_world_from_rover, info, uncertain=False)
        else:
            assert odom_prev_from_this is not None
            self._edge(k + 1, k, odom_prev_from_this, info, uncertain=False)
        self.n_keyframes += 1
        return k

    def add_prior(self, key: int, world_from_rover: np.ndarray, sigma_rot_rad: float,
                  sigma_xyz_m: float) -> None:
        """A global-registration measurement of keyframe ``key`` (diagonal noise)."""
        self.add_prior_information(key, world_from_rover, _diag_info(sigma_rot_rad, sigma_xyz_m))

    def add_prior_information(self, key: int, world_from_rover: np.ndarray,
                              information: np.ndarray) -> None:
        """A global-registration measurement with a full 6x6 information matrix."""
        self._check(key)
        self._edge(key + 1, ANCHOR, world_from_rover, information, uncertain=False)
        self.n_priors += 1

    def add_loop(self, key_a: int, key_b: int, a_from_b: np.ndarray, sigma_rot_rad: float,
                 sigma_xyz_m: float) -> None:
        """A loop closure: keyframe b measured in keyframe a's frame (prunable)."""
        self._check(key_a)
        self._check(key_b)
        self._edge(key_b + 1, key_a + 1, a_from_b, _diag_info(sigma_rot_rad, sigma_xyz_m),
                   uncertain=True)
        self.n_loops += 1

    def optimize(self) -> None:
        """Re-optimise every node (the anchor stays fixed)."""
        if not self._dirty:
            return
        reg = o3d.pipelines.registration
        option = reg.GlobalOptimizationOption(max_correspondence_distance=0.5,
                                              edge_prune_threshold=0.25,
                                              preference_loop_closure=1.0,
                                              reference_node=ANCHOR)
        with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
            reg.global_optimization(self._graph, reg.GlobalOptimizationLevenbergMarquardt(),
                                    reg.GlobalOptimizationConvergenceCriteria(), option)
        self._dirty = False

    def pose(self, key: int) -> np.ndarray:
        """Latest estimate (4, 4) world_from_rover of a keyframe."""
        self._check(key)
        return np.asarray(self._graph.nodes[key + 1].pose, dtype=float).copy()

    def poses(self) -> list[np.ndarray]:
        return [self.pose(k) for k in range(self.n_keyframes)]

    def _check(self, key: int) -> None:
        if not 0 <= key < self.n_keyframes:
            raise InvalidInput(f"pose-graph key {key} does not exist (have {self.n_keyframes})")
