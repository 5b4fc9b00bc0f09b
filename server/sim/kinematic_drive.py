"""A kinematic rover drive on a terrain mesh: ground-truth poses and sensor frames, no physics.

For LiDAR-localization development and benchmarks when dynamics do not matter: the rover
follows a planar path at constant speed; at each instant its four nominal wheel contacts
(``spec.footprint_m``) are dropped onto the mesh by vertical ray casts, a plane fit through
them gives roll and pitch, and the chassis sits ``-contact_z_nominal_m`` above that plane.
Frames: G world (z up), R rover. Units SI.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import rpy_to_matrix, wrap_angle
from server.sim.lidar import LidarModel
from server.sim.raycast import MeshRaycaster

WHEEL_SLIP_SIGMA = 0.03
"""Per-step relative wheel-travel noise of the kinematic drive (zero-mean slip)."""
WHEEL_SCALE_SIGMA = 0.005
"""Spread of the constant per-wheel travel scale error (rolling radius, systematic slip)."""


@dataclass
class DriveSample:
    """One instant of a kinematic drive: the sensor frame and the truth behind it."""

    frame: SensorFrame
    world_from_rover: np.ndarray  # (4, 4) truth
    distance_m: float  # path length driven so far


def s_curve_path(start_xy: tuple[float, float], heading_rad: float, length_m: float,
                 amplitude_m: float = 1.5, step_m: float = 0.05) -> np.ndarray:
    """A gentle S-curve of planar waypoints, (N, 2) in G (m), ``step_m`` apart along x'."""
    n = max(int(length_m / step_m), 2)
    s = np.linspace(0.0, length_m, n)
    lateral = amplitude_m * np.sin(2.0 * np.pi * s / max(length_m, 1e-9))
    c, si = np.cos(heading_rad), np.sin(heading_rad)
    x = start_xy[0] + c * s - si * lateral
    y = start_xy[1] + si * s + c * lateral
    return np.stack([x, y], axis=1)


class KinematicDrive:
    """Drive a rover kinematically along waypoints over a mesh, yielding 10 Hz sensor data.

    Args:
        spec: Rover spec (footprint, nominal contact height, LiDAR, IMU noise).
        vertices, triangles: Terrain mesh in G.
        seed: Seed for the LiDAR range noise and the gyro noise.
        lidar: A LidarModel to reuse (built from the mesh if None).
    """

    def __init__(self, spec: RoverSpec, vertices: np.ndarray, triangles: np.ndarray,
                 seed: int = 0, lidar: LidarModel | None = None) -> None:
        self.spec = spec
        self._ray = MeshRaycaster(vertices, triangles)
        self.lidar = lidar if lidar is not None else LidarModel(spec, vertices, triangles, seed)
        self._rng = np.random.default_rng([seed, 7])
        # Per-wheel rolling-radius error (a calibrated wheel is within ~0.5 %).
        self.wheel_scale = 1.0 + self._rng.normal(0.0, WHEEL_SCALE_SIGMA, 4)

    def pose_at(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Settled (4, 4) world_from_rover at planar (x, y, yaw) on the terrain."""
        fp = self.spec.footprint_array
        c, s = np.cos(yaw), np.sin(yaw)
        cx = x + c * fp[:, 0] - s * fp[:, 1]
        cy = y + s * fp[:, 0] + c * fp[:, 1]
        origins = np.stack([cx, cy, np.full(4, 1e3)], axis=1)
        rng, _ = self._ray.cast(origins, np.tile([0.0, 0.0, -1.0], (4, 1)))
        if not np.all(np.isfinite(rng)):
            raise InvalidInput(f"rover at ({x:.2f}, {y:.2f}) has a wheel off the mesh; "
                               "keep the path inside the site")
        cz = 1e3 - rng
        # Plane z = a + b*xr + c*yr through the contacts in the yaw-aligned frame.
        a_mat = np.stack([np.ones(4), fp[:, 0], fp[:, 1]], axis=1)
        coef, *_ = np.linalg.lstsq(a_mat, cz, rcond=None)
        pitch = -np.arctan(coef[1])
        roll = np.arctan(coef[2] * np.cos(pitch))
        t = np.eye(4)
        t[:3, :3] = rpy_to_matrix(roll, pitch, yaw)
        up = t[:3, 2]
        t[:3, 3] = np.array([x, y, coef[0]]) - self.spec.contact_z_nominal_m * up
        return t

    def _roll_wheels(self, joints: np.ndarray, prev: np.ndarray, pose: np.ndarray) -> None:
        """Advance steer (col 3) and wheel (col 4) encoders for the motion prev -> pose.

        Each wheel is steered along its contact's planar velocity in R and rolls its path
        length times a constant per-wheel scale (N(1, WHEEL_SCALE_SIGMA)) plus white slip
        N(0, WHEEL_SLIP_SIGMA) per step.
        """
        rel = np.linalg.inv(prev) @ pose
        dpsi = float(np.arctan2(rel[1, 0], rel[0, 0]))
        fp = self.spec.footprint_array
        d = np.stack([rel[0, 3] - dpsi * fp[:, 1], rel[1, 3] + dpsi * fp[:, 0]], axis=1)
        travel = np.linalg.norm(d, axis=1)
        for i in range(4):
            if travel[i] < 1e-9:
                continue
            steer = float(np.arctan2(d[i, 1], d[i, 0]))
            sign = 1.0
            if abs(steer) > np.pi / 2:  # drive backwards rather than steer past 90 deg
                steer = float(wrap_angle(steer + np.pi))
                sign = -1.0
            joints[i, 3] = steer
            slip = self.wheel_scale[i] + self._rng.normal(0.0, WHEEL_SLIP_SIGMA)
            joints[i, 4] += sign * travel[i] * slip / self.spec.wheel_radius_m

    def drive(self, waypoints_xy: np.ndarray, speed_mps: float | None = None,
              max_seconds: float | None = None, t0_s: float = 0.0) -> Iterator[DriveSample]:
        """Yield one DriveSample per LiDAR sweep along the waypoints at constant speed.

        Heading follows the path tangent. The gyro reads the true body rate from successive
        poses plus white noise (``spec.imu.gyro_noise_rad_s``), averaged over the sweep period.
        """
        wp = np.asarray(waypoints_xy, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2:
            raise InvalidInput("waypoints_xy must be (N>=2, 2) planar points in G")
        v = speed_mps if speed_mps is not None else self.spec.drive_speed_nominal_mps
        dt = 1.0 / self.spec.lidar.rate_hz
        seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        total = float(cum[-1])
        heading = np.arctan2(np.diff(wp[:, 1]), np.diff(wp[:, 0]))
        heading = np.unwrap(np.concatenate([heading, heading[-1:]]))
        prev: np.ndarray | None = None
        k = 0
        joints = np.zeros((4, 5))
        while True:
            t_s = t0_s + k * dt
            d = min(k * dt * v, total)
            x = float(np.interp(d, cum, wp[:, 0]))
            y = float(np.interp(d, cum, wp[:, 1]))
            yaw = float(wrap_angle(np.interp(d, cum, heading)))
            pose = self.pose_at(x, y, yaw)
            gyro = np.zeros(3)
            if prev is not None:
                self._roll_wheels(joints, prev, pose)
                rel = prev[:3, :3].T @ pose[:3, :3]
                ang = np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0))
                axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0],
                                 rel[1, 0] - rel[0, 1]])
                n = np.linalg.norm(axis)
                gyro = axis / n * ang / dt if n > 1e-12 else np.zeros(3)
            # White noise of the 100 Hz IMU averaged over the sweep period.
            n_avg = max(int(self.spec.imu.rate_hz * dt), 1)
            gyro = gyro + self._rng.normal(0.0, self.spec.imu.gyro_noise_rad_s / np.sqrt(n_avg), 3)
            frame = SensorFrame(t_s=t_s, gyro_rad_s=gyro, joint_positions_rad=joints.copy(),
                                accel_m_s2=pose[:3, :3].T @ np.array([0.0, 0.0, 1.315]),
                                lidar=self.lidar.scan(pose, t_s))
            yield DriveSample(frame=frame, world_from_rover=pose, distance_m=d)
            prev = pose
            k += 1
            if d >= total or (max_seconds is not None and k * dt > max_seconds):
                return
