"""Tuning of the LiDAR localizer, in one frozen dataclass (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SlamConfig:
    """Parameters of SlamLocalizer. Defaults were tuned on sites 1-3 (docs/benchmarks.md).

    Attributes:
        use_wheel_odometry: Predict translation between scans from the wheel encoders
            (else constant velocity); rotation always comes from the gyro.
        min_range_m, max_range_m: LiDAR returns outside this range are dropped.
        odom_every_scans: Register every this many sweeps; in between the pose follows the
            wheel-inertial prior (keeps the mean cost per sweep low).
        odom_downsample_m: Voxel size of the scan used for odometry.
        odom_voxel_m: Voxel size of odometry's Gaussian voxel map (VGICP target).
        odom_max_correspondence_m: VGICP correspondence cut-off.
        odom_map_horizon: Keyframe insertions a voxel survives unobserved in the odometry map.
        keyframe_distance_m, keyframe_angle_rad: A scan becomes a keyframe past either ...
        keyframe_interval_s: ... or this long after the previous keyframe (wheel slip makes
            distance unreliable; every keyframe gets a global registration). 2.5 s: on
            site 2 the PyBullet wheels slip 20-40 % and the prior drifts ~3 cm/s.
        odom_min_fitness: Odometry with fewer inliers than this is a failure.
        global_downsample_m: Voxel size of the global-map target and of registered clouds.
        global_every_keyframes: Register to the global map every this many keyframes.
        global_window_keyframes: Keyframe clouds merged into the cloud registered.
        global_max_correspondence_m: Correspondence cut-off of tracking registrations.
        accept_fitness: A global registration needs at least this inlier fraction ...
        accept_rmse_m: ... and at most this inlier RMSE ...
        accept_truncated_rms_m: ... and at most this RMS of surface distances clipped at
            5 cm (discriminates a shifted fit on smooth ground) ...
        max_correction_m, max_correction_rad: ... and must move the pose by less than this.
        global_sigma_xyz_m, global_sigma_rot_rad: Floor of the prior noise of an accepted
            registration (its GICP Hessian gives the rest).
        odom_sigma_per_m, odom_sigma_rot_per_rad: Odometry edge noise per metre / radian
            of motion (plus a floor).
        lost_after_rejections: This many rejected global registrations in a row = LOST.
        reloc_search_m, reloc_search_rad: Start-up relocalization searches this far around
            the initial guess (hypotheses on a grid), and reports failure beyond it.
        loop_radius_m, loop_min_separation: Loop-closure candidates: keyframes this close in
            position and at least this many keyframes apart.
        local_map_keyframes: Keyframes in the rolling-window local TerrainMap.
        local_map_resolution_m: Its voxel size.
        pose_graph_window_keyframes: The newest keyframes the pose graph optimises; older
            ones are frozen (open3d's solver is dense: over all keyframes its cost and
            memory grew with the square of the mission's length). Also the keyframes whose
            clouds are all kept for loop closure.
        loop_cloud_spacing_m: Older keyframes keep their clouds (loop-closure candidates)
            at least this far apart (m), so they grow with the ground covered, not with time.
    """

    use_wheel_odometry: bool = True
    min_range_m: float = 1.0
    max_range_m: float = 30.0
    odom_every_scans: int = 2
    odom_downsample_m: float = 0.4
    odom_voxel_m: float = 0.5
    odom_max_correspondence_m: float = 1.0
    odom_map_horizon: int = 40
    keyframe_distance_m: float = 0.5
    keyframe_angle_rad: float = math.radians(5.0)
    keyframe_interval_s: float = 2.5
    odom_min_fitness: float = 0.3
    global_downsample_m: float = 0.15
    global_every_keyframes: int = 1
    global_window_keyframes: int = 3
    global_max_correspondence_m: float = 0.5
    accept_fitness: float = 0.85
    accept_rmse_m: float = 0.05
    accept_truncated_rms_m: float = 0.025
    max_correction_m: float = 0.5
    max_correction_rad: float = math.radians(5.0)
    global_sigma_xyz_m: float = 0.005
    global_sigma_rot_rad: float = math.radians(0.1)
    odom_sigma_per_m: float = 0.2
    odom_sigma_rot_per_rad: float = 0.01
    lost_after_rejections: int = 5
    reloc_search_m: float = 1.5
    reloc_search_rad: float = math.radians(15.0)
    loop_radius_m: float = 2.0
    loop_min_separation: int = 20
    local_map_keyframes: int = 30
    local_map_resolution_m: float = 0.1
    pose_graph_window_keyframes: int = 60
    loop_cloud_spacing_m: float = 1.0
