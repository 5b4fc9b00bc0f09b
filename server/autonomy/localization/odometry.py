"""Scan-to-map LiDAR odometry: VGICP (small_gicp) against a rolling Gaussian voxel map.

Each scan is registered to a voxel map built from recent keyframes, from a prediction whose
translation follows constant velocity and whose rotation is the integrated IMU gyro. A scan
that moved past ``keyframe_distance_m`` or ``keyframe_angle_rad`` from the last keyframe is
inserted into the map and becomes a keyframe. Frames: O odometry (fixed at the first scan's
pose as given), R rover, L LiDAR (axes parallel to R, offset by the mount).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import small_gicp

from server.autonomy.errors import InvalidInput
from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.registration import eigen_ratio
from server.autonomy.localization.se3 import rotation_angle, so3_exp


@dataclass(frozen=True)
class OdometryStep:
    """The result of one scan.

    Attributes:
        odom_from_rover: (4, 4) pose of R in O.
        keyframe: This scan became a keyframe.
        fitness: Fraction of scan points matched in the voxel map.
        min_eigen_ratio: Translational conditioning of the registration (see registration).
        ok: The registration converged with enough inliers; when False the pose is the
            prediction (gyro rotation, constant velocity).
        points_rover: (M, 3) downsampled scan points in R (m).
    """

    odom_from_rover: np.ndarray
    keyframe: bool
    fitness: float
    min_eigen_ratio: float
    ok: bool
    points_rover: np.ndarray


def scan_to_rover(points_lidar: np.ndarray, mount_in_rover_m: tuple[float, float, float],
                  min_range_m: float, max_range_m: float) -> np.ndarray:
    """LiDAR returns (N, 3) in L -> points in R, dropping those outside the range window."""
    p = np.asarray(points_lidar, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidInput(f"LiDAR points must be (N, 3) in the LiDAR frame, got {p.shape}")
    r2 = np.einsum("ij,ij->i", p, p)
    keep = (r2 >= min_range_m * min_range_m) & (r2 <= max_range_m * max_range_m)  # NaN: False
    return p[keep] + np.asarray(mount_in_rover_m, dtype=np.float64)


class ScanOdometry:
    """LiDAR odometry with an IMU rotation prior.

    Args:
        config: Tuning (downsampling, voxel map, keyframe thresholds).
        odom_from_rover0: (4, 4) pose of the first scan in O (identity if None).
    """

    def __init__(self, config: SlamConfig, odom_from_rover0: np.ndarray | None = None) -> None:
        self.config = config
        self.pose = np.eye(4) if odom_from_rover0 is None else np.array(odom_from_rover0, float)
        self._delta = np.eye(4)
        self._voxelmap = small_gicp.GaussianVoxelMap(config.odom_voxel_m)
        self._voxelmap.set_lru(horizon=config.odom_map_horizon, clear_cycle=5)
        self._keyframe_pose: np.ndarray | None = None
        self._last_t: float | None = None

    def _predict(self, gyro_rotation: np.ndarray | None) -> np.ndarray:
        guess = self.pose @ self._delta
        if gyro_rotation is not None:
            guess[:3, :3] = self.pose[:3, :3] @ gyro_rotation
        return guess

    def update(self, points_rover: np.ndarray, gyro_rotation: np.ndarray | None) -> OdometryStep:
        """Register one scan (already in R and range-cropped).

        Args:
            points_rover: (N, 3) scan points in R (m).
            gyro_rotation: (3, 3) rotation of R from the previous scan to this one,
                integrated from the gyro, or None to use constant angular velocity.
        """
        cfg = self.config
        cloud, _ = small_gicp.preprocess_points(points_rover, downsampling_resolution=
                                                cfg.odom_downsample_m, num_neighbors=10,
                                                num_threads=1)
        pts = np.asarray(cloud.points())[:, :3].copy()
        if self._keyframe_pose is None:
            if len(pts) < 50:
                raise InvalidInput(f"the first LiDAR scan has {len(pts)} usable points (< 50); "
                                   "odometry cannot start on an empty scene")
            self._voxelmap.insert(cloud, self.pose)
            self._keyframe_pose = self.pose.copy()
            return OdometryStep(self.pose.copy(), True, 1.0, 1.0, True, pts)
        guess = self._predict(gyro_rotation)
        fitness, ratio, ok = 0.0, 0.0, False
        new_pose = guess
        if len(pts) >= 50:
            res = small_gicp.align(self._voxelmap, cloud, guess,
                                   max_correspondence_distance=cfg.odom_max_correspondence_m,
                                   num_threads=1)
            fitness = float(res.num_inliers) / max(len(pts), 1)
            ratio = eigen_ratio(np.asarray(res.H))
            ok = bool(res.converged) and fitness >= cfg.odom_min_fitness
            if ok:
                new_pose = np.asarray(res.T_target_source, dtype=np.float64).copy()
        self._delta = np.linalg.inv(self.pose) @ new_pose
        self.pose = new_pose
        rel = np.linalg.inv(self._keyframe_pose) @ new_pose
        keyframe = ok and (float(np.linalg.norm(rel[:3, 3])) > cfg.keyframe_distance_m
                           or rotation_angle(rel[:3, :3]) > cfg.keyframe_angle_rad)
        if keyframe:
            self._voxelmap.insert(cloud, new_pose)
            self._keyframe_pose = new_pose.copy()
        return OdometryStep(new_pose.copy(), keyframe, fitness, ratio, ok, pts)


def gyro_rotation(gyro_rad_s: np.ndarray, dt_s: float) -> np.ndarray:
    """Rotation of R over ``dt_s`` at constant body rate ``gyro_rad_s`` (3,) in R."""
    return so3_exp(np.asarray(gyro_rad_s, dtype=np.float64) * float(dt_s))
