"""Keyframe pose graph optimised incrementally with GTSAM's iSAM2.

Nodes are keyframe poses world_from_rover (R in G). Edges: odometry between consecutive
keyframes, unary priors from accepted global-map registrations, and loop closures between
revisited keyframes (Huber-robust). GTSAM's Pose3 tangent order is (rotation, translation).
"""

from __future__ import annotations

import gtsam
import numpy as np

from server.autonomy.errors import InvalidInput


def _sigmas(rot_rad: float, xyz_m: float) -> gtsam.noiseModel.Diagonal:
    return gtsam.noiseModel.Diagonal.Sigmas(np.array([rot_rad] * 3 + [xyz_m] * 3, dtype=float))


class PoseGraph:
    """Incremental keyframe graph.

    Keys are consecutive ints from 0. Call ``add_keyframe`` for each new keyframe (with the
    odometry edge from the previous one), then optionally ``add_prior`` / ``add_loop``, then
    ``optimize``.
    """

    def __init__(self) -> None:
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(0.01)
        self._isam = gtsam.ISAM2(params)
        self._graph = gtsam.NonlinearFactorGraph()
        self._values = gtsam.Values()
        self._estimate: dict[int, np.ndarray] = {}
        self.n_keyframes = 0
        self.n_priors = 0
        self.n_loops = 0

    def add_keyframe(self, guess_world_from_rover: np.ndarray,
                     odom_prev_from_this: np.ndarray | None, sigma_rot_rad: float,
                     sigma_xyz_m: float) -> int:
        """Add a keyframe node; the first one gets a prior at the guess with these sigmas.

        Returns:
            The keyframe's key.
        """
        k = self.n_keyframes
        noise = _sigmas(sigma_rot_rad, sigma_xyz_m)
        if k == 0:
            self._graph.add(gtsam.PriorFactorPose3(k, gtsam.Pose3(guess_world_from_rover), noise))
        else:
            if odom_prev_from_this is None:
                raise InvalidInput("keyframes after the first need their odometry edge")
            self._graph.add(gtsam.BetweenFactorPose3(k - 1, k, gtsam.Pose3(odom_prev_from_this),
                                                     noise))
        self._values.insert(k, gtsam.Pose3(guess_world_from_rover))
        self._estimate[k] = np.array(guess_world_from_rover, dtype=float)
        self.n_keyframes += 1
        return k

    def add_prior(self, key: int, world_from_rover: np.ndarray, sigma_rot_rad: float,
                  sigma_xyz_m: float) -> None:
        """A global-registration measurement of keyframe ``key``."""
        self._check(key)
        self._graph.add(gtsam.PriorFactorPose3(key, gtsam.Pose3(world_from_rover),
                                               _sigmas(sigma_rot_rad, sigma_xyz_m)))
        self.n_priors += 1

    def add_prior_information(self, key: int, world_from_rover: np.ndarray,
                              information: np.ndarray) -> None:
        """A global-registration measurement with a full 6x6 information matrix
        (rotation, translation order), e.g. from the GICP Hessian."""
        self._check(key)
        info = np.asarray(information, dtype=float)
        if info.shape != (6, 6) or not np.all(np.isfinite(info)):
            raise InvalidInput("prior information must be a finite 6x6 matrix")
        self._graph.add(gtsam.PriorFactorPose3(key, gtsam.Pose3(world_from_rover),
                                               gtsam.noiseModel.Gaussian.Information(info)))
        self.n_priors += 1

    def add_loop(self, key_a: int, key_b: int, a_from_b: np.ndarray, sigma_rot_rad: float,
                 sigma_xyz_m: float) -> None:
        """A loop closure: keyframe b measured in keyframe a's frame (Huber-robust)."""
        self._check(key_a)
        self._check(key_b)
        robust = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(1.345),
                                                _sigmas(sigma_rot_rad, sigma_xyz_m))
        self._graph.add(gtsam.BetweenFactorPose3(key_a, key_b, gtsam.Pose3(a_from_b), robust))
        self.n_loops += 1

    def optimize(self) -> None:
        """Fold pending factors into iSAM2 and refresh every estimate."""
        if self._graph.size() == 0 and self._values.size() == 0:
            return
        self._isam.update(self._graph, self._values)
        self._graph = gtsam.NonlinearFactorGraph()
        self._values = gtsam.Values()
        est = self._isam.calculateEstimate()
        for k in range(self.n_keyframes):
            self._estimate[k] = est.atPose3(k).matrix()

    def pose(self, key: int) -> np.ndarray:
        """Latest estimate (4, 4) world_from_rover of a keyframe."""
        self._check(key)
        return self._estimate[key].copy()

    def poses(self) -> list[np.ndarray]:
        return [self._estimate[k].copy() for k in range(self.n_keyframes)]

    def _check(self, key: int) -> None:
        if not 0 <= key < self.n_keyframes:
            raise InvalidInput(f"pose-graph key {key} does not exist (have {self.n_keyframes})")
