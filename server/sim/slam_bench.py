"""LiDAR-localization benchmark on a generated site against the simulator's ground truth.

The rover drives an S-curve. By default it is the PyBullet rover as missions run it
(server/sim/pybullet_path_drive.py: wheel slip, active suspension, 20 Hz frames with a
10 Hz LiDAR; steered on the true pose); ``drive="kinematic"`` drives it kinematically
instead (server/sim/kinematic_drive.py: poses along the curve, z/roll/pitch from the
terrain under the wheels, no slip; the LiDAR and gyro are simulated from the true poses).
Times and errors are taken at the sweeps. Two localizers see the same frames: SLAM with the site's global survey map
(started from an initial guess ``guess_m`` / ``guess_deg`` off), and odometry only (no global
map, started at the true pose) for the drift figure. Start-up relocalization is also tried
from 1 m / 10 deg (must succeed) and 5 m / 90 deg (must report failure) on the first scan.
Frames: G world, R rover; SI units.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.global_registration import GlobalRegistrar
from server.autonomy.localization.odometry import scan_to_rover
from server.autonomy.localization.slam import SlamLocalizer
from server.autonomy.localization.state import LocalizerHealth
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.transforms import Pose, rpy_to_matrix
from server.sim.kinematic_drive import DriveSample, KinematicDrive, s_curve_path
from server.sim.pybullet_path_drive import pybullet_path_drive
from server.sim.site import Site

EDGE_MARGIN_M = 2.0
DRIVES = ("pybullet", "kinematic")


@dataclass(frozen=True)
class SlamBenchConfig:
    """What to run: site, seeds, drive length/time and the start-up guess error."""

    site_id: int = 1
    seed: int = 0
    size_m: float = 40.0
    seconds: float = 200.0
    length_m: float = 20.0
    speed_mps: float | None = None  # None: spec.drive_speed_nominal_mps
    guess_m: float = 1.0
    guess_deg: float = 10.0
    drive: str = "pybullet"


def offset_pose(pose: np.ndarray, dist_m: float, bearing_rad: float, yaw_rad: float) -> np.ndarray:
    """``pose`` moved dist_m along bearing (in G) and turned yaw_rad about z."""
    g = np.array(pose, dtype=float)
    g[:2, 3] += dist_m * np.array([math.cos(bearing_rad), math.sin(bearing_rad)])
    g[:3, :3] = rpy_to_matrix(0.0, 0.0, yaw_rad) @ g[:3, :3]
    return g


def bench_path(site: Site, length_m: float) -> np.ndarray:
    """A 20 m-class S-curve from the site's suggested start that stays inside the site.

    Heads towards the first suggested goal if that fits, else tries other headings.
    """
    if site.mission is not None:
        x0, y0, _ = site.mission.start
        gx, gy = site.mission.goals[0]
        first = math.atan2(gy - y0, gx - x0)
    else:
        x0 = y0 = site.size_m / 2.0
        first = 0.0
    lo, hi = EDGE_MARGIN_M, site.size_m - EDGE_MARGIN_M
    for k in range(16):
        heading = first + (k // 2 + (k % 2)) * (math.pi / 8.0) * (1 if k % 2 else -1)
        path = s_curve_path((x0, y0), heading, length_m, amplitude_m=1.5)
        if np.all((path >= lo) & (path <= hi)):
            return path
    raise InvalidInput(f"no {length_m} m S-curve from ({x0:.1f}, {y0:.1f}) fits inside the "
                       f"{site.size_m} m site; use a bigger site or a shorter drive")


def _trans_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3]))


def relocalization_checks(registrar: GlobalRegistrar, spec: RoverSpec, config: SlamConfig,
                          points_lidar: np.ndarray, truth: np.ndarray) -> dict[str, Any]:
    """Start-up relocalization from 1 m / 10 deg and from 5 m / 90 deg on one scan."""
    pts = scan_to_rover(points_lidar, spec.lidar.mount_in_rover_m, config.min_range_m,
                        config.max_range_m)
    out: dict[str, Any] = {}
    for name, dist, deg in (("reloc_1m_10deg", 1.0, 10.0), ("reloc_5m_90deg", 5.0, 90.0)):
        t0 = time.perf_counter()
        fix = registrar.relocalize(pts, offset_pose(truth, dist, 2.0, math.radians(deg)))
        out[name] = {"accepted": fix.accepted, "reason": fix.reason,
                     "error_m": _trans_err(fix.world_from_rover, truth),
                     "fitness": fix.registration.fitness, "sigma_m": fix.registration.sigma_m, "s": time.perf_counter() - t0}
    return out


def run_slam_bench(cfg: SlamBenchConfig, site: Site, global_map: Any,
                   spec: RoverSpec = DEFAULT_SPEC) -> dict[str, Any]:
    """Drive, localize two ways, and return the metrics (JSON-able dict).

    Args:
        cfg: What to run.
        site: The generated site (mesh in G).
        global_map: Its TerrainMap from the survey (``surface_points`` are used).
        spec: Rover spec.
    """
    if cfg.drive not in DRIVES:
        raise InvalidInput(f"drive must be one of {DRIVES}, got {cfg.drive!r}")
    slam_cfg = SlamConfig()
    path = bench_path(site, cfg.length_m)
    if cfg.drive == "kinematic":
        samples: Iterator[DriveSample] = KinematicDrive(
            spec, site.vertices, site.triangles, seed=cfg.seed).drive(
                path, speed_mps=cfg.speed_mps, max_seconds=cfg.seconds)
    else:
        samples = pybullet_path_drive(site, spec, path, cfg.seed, speed_mps=cfg.speed_mps,
                                      max_seconds=cfg.seconds)
    slam: SlamLocalizer | None = None
    odom: SlamLocalizer | None = None
    slam_err: list[float] = []
    odom_err: list[float] = []
    health: dict[str, int] = {h.value: 0 for h in LocalizerHealth}
    slam_ms: list[float] = []
    odom_ms: list[float] = []
    frame_ms: list[float] = []  # updates without a sweep (gyro, encoders)
    slam_thread_ms: list[float] = []  # this thread's CPU: the LiDAR worker and other jobs apart
    reloc: dict[str, Any] = {}
    distance = 0.0
    wall0 = time.perf_counter()
    for s in samples:
        truth = s.world_from_rover
        if slam is None and s.frame.lidar is None:
            continue  # start both localizers on the first sweep
        if slam is None:
            guess = offset_pose(truth, cfg.guess_m, 2.0, math.radians(cfg.guess_deg))
            t0 = time.perf_counter()
            slam = SlamLocalizer(spec, global_map, Pose.from_matrix(guess), seed=cfg.seed)
            setup_s = time.perf_counter() - t0
            odom = SlamLocalizer(spec, None, Pose.from_matrix(truth), seed=cfg.seed)
            assert s.frame.lidar is not None
            assert slam._registrar is not None
            reloc = relocalization_checks(slam._registrar, spec, slam_cfg,
                                          s.frame.lidar.points_sensor, truth)
        assert odom is not None
        t0, c0 = time.perf_counter(), time.thread_time()
        st = slam.update(s.frame)
        t1, c1 = time.perf_counter(), time.thread_time()
        so = odom.update(s.frame)
        t2 = time.perf_counter()
        distance = s.distance_m
        if s.frame.lidar is None:
            frame_ms.append((t1 - t0) * 1e3)
            continue
        slam_ms.append((t1 - t0) * 1e3)
        slam_thread_ms.append((c1 - c0) * 1e3)
        odom_ms.append((t2 - t1) * 1e3)
        health[st.health.value] += 1
        slam_err.append(_trans_err(st.world_from_rover.matrix(), truth))
        odom_err.append(_trans_err(so.world_from_rover.matrix(), truth))
    if slam is None or distance <= 0.0:
        raise InvalidInput("the drive produced no motion; give --seconds > 0")
    se, oe = np.array(slam_err), np.array(odom_err)
    # The first scan includes start-up relocalization: report it apart from tracking.
    return {
        "site": cfg.site_id, "seed": cfg.seed, "size_m": cfg.size_m, "drive": cfg.drive,
        "distance_m": distance, "scans": len(se), "seconds": len(se) / spec.lidar.rate_hz,
        "initial_guess_error": {"m": cfg.guess_m, "deg": cfg.guess_deg},
        "ate_rmse_m": float(np.sqrt(np.mean(se**2))),
        "ate_max_m": float(se.max()),
        "final_error_m": float(se[-1]),
        "odometry_drift_pct": 100.0 * float(oe[-1]) / distance,
        "odometry_max_error_m": float(oe.max()),
        "mean_scan_ms": float(np.mean(slam_ms[1:])) if len(slam_ms) > 1 else slam_ms[0],
        "mean_scan_cpu_ms": st.stats.get("mean_scan_cpu_ms", 0.0),
        "median_scan_ms": float(np.median(slam_ms[1:])) if len(slam_ms) > 1 else slam_ms[0],
        "p95_scan_ms": float(np.percentile(slam_ms, 95)),
        "startup_ms": slam_ms[0], "setup_s": setup_s,
        "median_scan_thread_cpu_ms": float(np.median(slam_thread_ms[1:] or slam_thread_ms)),
        "p95_scan_thread_cpu_ms": float(np.percentile(slam_thread_ms, 95)),
        "mean_frame_ms": float(np.mean(frame_ms)) if frame_ms else 0.0,
        "frames_without_sweep": len(frame_ms),
        "odometry_mean_scan_ms": float(np.mean(odom_ms)),
        "health_counts": health, "final_health": st.health.value,
        "final_fitness": st.fitness, "final_inlier_rmse_m": st.inlier_rmse_m,
        "stats": st.stats, **reloc,
        "wall_s": time.perf_counter() - wall0,
    }
