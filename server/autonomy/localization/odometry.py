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
from server.autonomy.localization.se3 import rotation_angle, rotvec, so3_exp

HESSIAN_INFLATION = 20.0
"""VGICP's Hessian is divided by this before fusion: successive scans registered to the
same voxel map are not independent measurements."""
ODOM_MAX_ITERATIONS = 10
"""VGICP iterations per scan (the wheel-inertial prediction starts it close)."""
LEVER_ARM_M = 5.0
"""Rotation-to-translation scale (m/rad) when judging which directions are constrained."""
MIN_INFORMATION = 1e5
"""VGICP directions with less information (1/m^2, i.e. sigma > ~3 mm per scan) are not
used by odometry."""
CONST_VEL_SIGMA_M = 0.03
"""Translation uncertainty per scan of a constant-velocity prediction (m)."""
MAX_COV = np.diag([0.1**2] * 3 + [1.0] * 3)
"""Cap of the odometry covariance (rad^2, m^2)."""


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
        self._cov = np.diag([1e-8] * 3 + [1e-6] * 3)
        self._voxelmap = small_gicp.GaussianVoxelMap(config.odom_voxel_m)
        self._voxelmap.set_lru(horizon=config.odom_map_horizon, clear_cycle=5)
        self._keyframe_pose: np.ndarray | None = None
        self._last_t: float | None = None

    def update(self, points_rover: np.ndarray, motion: np.ndarray | None = None,
               motion_cov: np.ndarray | None = None, translation_known: bool = True,
               force_keyframe: bool = False) -> OdometryStep:
        """Register one scan (already in R and range-cropped), fused with a motion prior.

        Args:
            points_rover: (N, 3) scan points in R (m).
            motion: (4, 4) prev_from_cur, R's motion since the previous scan from the gyro
                (and wheel encoders), or None for constant velocity.
            motion_cov: Its 6x6 covariance in (rotation, translation) order; None: loose.
            translation_known: False if ``motion`` carries only a rotation (no encoders):
                the translation is then predicted by constant velocity.
            force_keyframe: Make this scan a keyframe if it registered (time-based
                keyframes, so slow or slipping drives still get global corrections).

        The VGICP result and the prediction are fused in the tangent space at the
        prediction, weighting VGICP by its Hessian (information), so directions the
        geometry does not constrain (flat ground: x, y, yaw) follow the motion prior.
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
        step = self._delta.copy() if motion is None else np.array(motion, dtype=float)
        if motion is not None and not translation_known:
            step[:3, 3] = self._delta[:3, 3]
        q = np.diag([1e-4] * 3 + [CONST_VEL_SIGMA_M**2] * 3) if motion_cov is None or \
            not translation_known else np.asarray(motion_cov, dtype=float)
        guess = self.pose @ step
        cov_pred = np.minimum(self._cov + q, MAX_COV) if np.all(np.isfinite(q)) else MAX_COV
        fitness, ratio, ok = 0.0, 0.0, False
        new_pose = guess
        if len(pts) >= 50:
            res = small_gicp.align(self._voxelmap, cloud, guess,
                                   max_correspondence_distance=cfg.odom_max_correspondence_m,
                                   num_threads=1, max_iterations=ODOM_MAX_ITERATIONS)
            fitness = float(res.num_inliers) / max(len(pts), 1)
            h = np.asarray(res.H, dtype=np.float64)
            ratio = eigen_ratio(h)
            # Not converging within max_iterations is common along weak directions; the
            # fusion below down-weights those, so only the inlier fraction decides.
            ok = fitness >= cfg.odom_min_fitness and bool(np.all(np.isfinite(h)))
            if ok:
                icp = np.asarray(res.T_target_source, dtype=np.float64)
                info = usable_information(h, drop_weak=motion is not None and translation_known)
                new_pose, self._cov = fuse(guess, cov_pred, icp, info)
        if not ok:
            self._cov = cov_pred
        self._delta = np.linalg.inv(self.pose) @ new_pose
        self.pose = new_pose
        rel = np.linalg.inv(self._keyframe_pose) @ new_pose
        keyframe = ok and (force_keyframe or float(np.linalg.norm(rel[:3, 3])) > cfg.keyframe_distance_m
                           or rotation_angle(rel[:3, :3]) > cfg.keyframe_angle_rad)
        if keyframe:
            self._voxelmap.insert(cloud, new_pose)
            self._keyframe_pose = new_pose.copy()
        return OdometryStep(new_pose.copy(), keyframe, fitness, ratio, ok, pts)


def usable_information(hessian: np.ndarray, drop_weak: bool = True) -> np.ndarray:
    """The part of a VGICP Hessian that odometry trusts, divided by HESSIAN_INFLATION.

    Rotations are scaled to metres at LEVER_ARM_M; eigen-directions with less information
    than MIN_INFORMATION (1/m^2) are dropped: scan-to-map registration on near-flat ground
    is biased towards the keyframe (the ring pattern moves with the sensor), and there the
    wheel-inertial prediction is better. With ``drop_weak`` False (no wheel prior) every
    direction is kept. Returns a 6x6 (rotation, translation) matrix.
    """
    d = np.array([LEVER_ARM_M] * 3 + [1.0] * 3)
    hs = hessian / np.outer(d, d)
    ev, vec = np.linalg.eigh(0.5 * (hs + hs.T))
    keep = ev >= (MIN_INFORMATION if drop_weak else 0.0)
    hk = (vec[:, keep] * ev[keep]) @ vec[:, keep].T
    return hk * np.outer(d, d) / HESSIAN_INFLATION


def fuse(guess: np.ndarray, cov: np.ndarray, measured: np.ndarray,
         information: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fuse a prediction (pose, 6x6 covariance) with a measured pose of given information.

    Both live in the right-perturbation tangent space at ``guess`` (rotation, translation),
    the convention of small_gicp's Hessian. Returns (pose, covariance).
    """
    d = np.linalg.inv(guess) @ measured
    delta = np.concatenate([rotvec(d[:3, :3]), d[:3, 3]])
    info_post = np.linalg.inv(cov) + information
    cov_post = np.linalg.inv(info_post)
    cov_post = 0.5 * (cov_post + cov_post.T)
    df = cov_post @ (information @ delta)
    out = guess.copy()
    upd = np.eye(4)
    upd[:3, :3] = so3_exp(df[:3])
    upd[:3, 3] = df[3:]
    return out @ upd, cov_post


def gyro_rotation(gyro_rad_s: np.ndarray, dt_s: float) -> np.ndarray:
    """Rotation of R over ``dt_s`` at constant body rate ``gyro_rad_s`` (3,) in R."""
    return so3_exp(np.asarray(gyro_rad_s, dtype=np.float64) * float(dt_s))
