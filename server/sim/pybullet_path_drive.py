"""Drive the PyBullet rover along planar waypoints, yielding each 20 Hz sensor frame.

The SLAM benchmark's default drive: the rover as missions run it (wheel slip on the mesh,
active suspension from the MobilityController, the LiDAR at 10 Hz on every other control
tick), steered by pure pursuit on the TRUE pose, so the localizer under test never closes
the loop on itself. Frames: G world, R rover; SI units.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.mobility import MobilityController
from server.autonomy.path import Mode
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import wrap_angle
from server.sim.kinematic_drive import DriveSample
from server.sim.sim_rover import SimRover
from server.sim.site import Site

CONTROL_DT_S = 0.05
"""Control period (s), as the navigator runs it."""
LOOKAHEAD_M = 0.6
"""Pure-pursuit lookahead along the waypoints (m)."""
YAW_GAIN = 1.0
"""Yaw rate per radian of heading error to the lookahead point (1/s)."""


def pybullet_path_drive(site: Site, spec: RoverSpec, waypoints_xy: np.ndarray, seed: int,
                        speed_mps: float | None = None, max_seconds: float | None = None,
                        mode: Mode = Mode.ACTIVE) -> Iterator[DriveSample]:
    """Yield a DriveSample per control tick until the path's end or ``max_seconds``.

    Args:
        site: The site (mesh in G).
        spec: Rover spec.
        waypoints_xy: (N >= 2, 2) path in G (m); the rover starts at the first point,
            facing the second.
        seed: Simulator seed (IMU and LiDAR noise).
        speed_mps: Forward speed (default ``spec.drive_speed_nominal_mps``).
        max_seconds: Sim-time limit of the drive (s).
        mode: Mobility mode of the whole drive.
    """
    wp = np.asarray(waypoints_xy, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2:
        raise InvalidInput("waypoints_xy must be (N>=2, 2) planar points in G")
    v = spec.drive_speed_nominal_mps if speed_mps is None else float(speed_mps)
    if not v > 0:
        raise InvalidInput(f"speed_mps must be > 0, got {v}")
    heading0 = math.atan2(wp[1, 1] - wp[0, 1], wp[1, 0] - wp[0, 0])
    seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    mobility = MobilityController(spec)
    max_wz = v / 0.5  # no tighter than a 0.5 m radius
    with SimRover(site, spec, start=(float(wp[0, 0]), float(wp[0, 1]), heading0),
                  seed=seed) as rover:
        distance = 0.0
        last_xy: np.ndarray | None = None
        t0: float | None = None
        while True:
            frame = rover.read()
            pose = rover.truth().world_from_rover
            xy = np.array([pose.x, pose.y])
            if last_xy is not None:
                distance += float(np.linalg.norm(xy - last_xy))
            last_xy = xy
            t0 = frame.t_s if t0 is None else t0
            yield DriveSample(frame=frame, world_from_rover=pose.matrix(), distance_m=distance)
            near = int(np.argmin(np.linalg.norm(wp - xy, axis=1)))
            if near >= len(wp) - 1 and np.linalg.norm(wp[-1] - xy) < 0.2:
                return
            if max_seconds is not None and frame.t_s - t0 >= max_seconds:
                return
            target = float(cum[near]) + LOOKAHEAD_M
            if target >= cum[-1] and np.linalg.norm(wp[-1] - xy) < 0.2:
                return
            gx = float(np.interp(target, cum, wp[:, 0]))
            gy = float(np.interp(target, cum, wp[:, 1]))
            err = float(wrap_angle(math.atan2(gy - pose.y, gx - pose.x) - pose.yaw))
            wz = float(np.clip(YAW_GAIN * err, -max_wz, max_wz))
            vx = v * max(0.0, math.cos(err))
            rover.command(mobility.update(frame, vx, wz, mode, None, CONTROL_DT_S))
            rover.step(CONTROL_DT_S)
