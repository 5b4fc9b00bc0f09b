"""Odometry library comparison on a generated site (why small_gicp was chosen).

Each backend sees the same kinematic drive (server/sim/kinematic_drive.py) and estimates
the rover's motion from LiDAR sweeps (plus the gyro where the backend takes a prior):

- ``small_gicp_vgicp``: small_gicp VGICP scan-to-voxel-map, gyro rotation prior, constant
  velocity (ScanOdometry without wheel encoders);
- ``open3d_icp``: open3d legacy point-to-plane ICP against the last keyframe, gyro prior;
- ``kiss_icp``: KISS-ICP 1.3.0's own pipeline (point-to-point, adaptive threshold,
  constant-velocity prediction; it takes no IMU);
- ``ours``: SlamLocalizer without a global map (wheel-inertial prior fused with VGICP).

Reported per backend: end error as % of the distance, max error, mean ms per sweep.
Frames: G world, R rover; SI units.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import open3d as o3d

from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.odometry import ScanOdometry, gyro_rotation, scan_to_rover
from server.autonomy.localization.se3 import inverse, rotation_angle
from server.autonomy.localization.slam import SlamLocalizer
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose
from server.sim.kinematic_drive import KinematicDrive
from server.sim.site import Site
from server.sim.slam_bench import bench_path

Backend = Callable[[SensorFrame, np.ndarray], np.ndarray]
"""(frame, points in R) -> world_from_rover estimate (4, 4)."""

BACKENDS = ("small_gicp_vgicp", "open3d_icp", "kiss_icp", "ours")


def _rotation_prior(frame: SensorFrame, dt_s: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = gyro_rotation(frame.gyro_rad_s, dt_s)
    return t


def make_backend(name: str, spec: RoverSpec, start: np.ndarray) -> Backend:
    """A stateful odometry function for one backend, starting at the true pose."""
    cfg = SlamConfig()
    dt = 1.0 / spec.lidar.rate_hz
    if name == "small_gicp_vgicp":
        odo = ScanOdometry(cfg, start)
        first = [True]

        def vgicp(frame: SensorFrame, pts: np.ndarray) -> np.ndarray:
            if first[0]:
                first[0] = False
                return odo.update(pts).odom_from_rover
            return odo.update(pts, _rotation_prior(frame, dt), translation_known=False) \
                .odom_from_rover
        return vgicp
    if name == "open3d_icp":
        reg = o3d.pipelines.registration
        state: dict[str, Any] = {"pose": start.copy(), "delta": np.eye(4), "kf": None}

        def o3d_icp(frame: SensorFrame, pts: np.ndarray) -> np.ndarray:
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts)) \
                .voxel_down_sample(cfg.odom_downsample_m)
            pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=1.0, max_nn=20))
            if state["kf"] is None:
                state["kf"] = (pc, state["pose"].copy())
                return state["pose"]
            guess = state["pose"] @ state["delta"]
            guess[:3, :3] = state["pose"][:3, :3] @ gyro_rotation(frame.gyro_rad_s, dt)
            kpc, kpose = state["kf"]
            r = reg.registration_icp(pc, kpc, cfg.odom_max_correspondence_m,
                                     inverse(kpose) @ guess,
                                     reg.TransformationEstimationPointToPlane(),
                                     reg.ICPConvergenceCriteria(max_iteration=20))
            new = kpose @ np.asarray(r.transformation)
            state["delta"] = inverse(state["pose"]) @ new
            state["pose"] = new
            rel = inverse(kpose) @ new
            if np.linalg.norm(rel[:3, 3]) > cfg.keyframe_distance_m or \
                    rotation_angle(rel[:3, :3]) > cfg.keyframe_angle_rad:
                state["kf"] = (pc, new.copy())
            return new
        return o3d_icp
    if name == "kiss_icp":
        # kiss_icp: an optional comparison backend, loaded only when asked for
        from kiss_icp.config import KISSConfig
        from kiss_icp.kiss_icp import KissICP

        kc = KISSConfig()
        kc.data.max_range = cfg.max_range_m
        kc.data.min_range = cfg.min_range_m
        kc.data.deskew = False
        kc.mapping.voxel_size = 0.5
        kc.registration.max_num_threads = 1
        kiss = KissICP(kc)

        def kiss_icp(frame: SensorFrame, pts: np.ndarray) -> np.ndarray:
            kiss.register_frame(pts, np.zeros(len(pts)))
            return start @ np.asarray(kiss.last_pose)
        return kiss_icp
    if name == "ours":
        loc = SlamLocalizer(spec, None, Pose.from_matrix(start))

        def ours(frame: SensorFrame, pts: np.ndarray) -> np.ndarray:
            return loc.update(frame).world_from_rover.matrix()
        return ours
    raise ValueError(f"unknown backend {name!r}; choose from {BACKENDS}")


def compare_odometry(site: Site, spec: RoverSpec, seconds: float, seed: int = 0,
                     backends: tuple[str, ...] = BACKENDS) -> dict[str, Any]:
    """Run every backend on the same drive; returns per-backend metrics."""
    cfg = SlamConfig()
    drive = KinematicDrive(spec, site.vertices, site.triangles, seed=seed)
    length = min(20.0, site.size_m - 6.0)
    samples = list(drive.drive(bench_path(site, length), max_seconds=seconds))
    scans = [scan_to_rover(s.frame.lidar.points_sensor, spec.lidar.mount_in_rover_m,
                           cfg.min_range_m, cfg.max_range_m) if s.frame.lidar is not None
             else np.zeros((0, 3)) for s in samples]
    out: dict[str, Any] = {"site": site.site_id, "distance_m": samples[-1].distance_m,
                           "scans": len(samples), "backends": {}}
    for name in backends:
        fn = make_backend(name, spec, samples[0].world_from_rover)
        errs, ms = [], []
        for s, pts in zip(samples, scans, strict=True):
            t0 = time.perf_counter()
            est = fn(s.frame, pts)
            ms.append((time.perf_counter() - t0) * 1e3)
            errs.append(float(np.linalg.norm(est[:3, 3] - s.world_from_rover[:3, 3])))
        finite = bool(np.all(np.isfinite(errs)))
        out["backends"][name] = {
            "drift_pct": 100.0 * errs[-1] / max(samples[-1].distance_m, 1e-9) if finite else None,
            "max_error_m": max(errs) if finite else None, "diverged": not finite,
            "mean_scan_ms": float(np.mean(ms[1:]))}
    return out
