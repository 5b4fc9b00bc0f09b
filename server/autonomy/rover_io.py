"""The engine's boundary to a rover: simulated (server/sim) or, one day, hardware.

Joint arrays are indexed ``[limb, joint]`` with limbs 1..4 at rows 0..3 and joints in
``JOINT_NAMES`` order. Angles in rad, rates in rad/s, torques in N m, currents in A.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from server.autonomy.transforms import Pose

JOINT_NAMES: tuple[str, ...] = ("hip_pitch", "knee_pitch", "ankle_pitch", "steer", "wheel")
"""Joint order within a limb."""

N_LIMBS = 4
N_JOINTS = len(JOINT_NAMES)


def _zeros() -> np.ndarray:
    return np.zeros((N_LIMBS, N_JOINTS))


@dataclass
class LidarScan:
    """One LiDAR sweep.

    Attributes:
        t_s: Time of the sweep (s).
        points_sensor: (N, 3) returns in the LiDAR frame (m), the rover body masked out.
    """

    t_s: float
    points_sensor: np.ndarray


@dataclass
class SensorFrame:
    """Everything the autonomy may read at one instant (no ground truth).

    Attributes:
        t_s: Time (s).
        joint_positions_rad: (4, 5) encoder angles (wheel angle unwrapped).
        joint_velocities_rad_s: (4, 5) joint rates.
        joint_torques_nm: (4, 5) joint torques.
        motor_currents_a: (4, 5) motor currents, I = tau / (k_emf N).
        winding_temps_c: (4, 5) winding temperatures from the thermal model.
        wheel_wrenches_rover: (4, 6) force (N) and torque (N m) at each steering joint,
            expressed in R, as the 6-axis sensors measure the load on the chassis.
        gyro_rad_s: (3,) IMU angular rate in R.
        accel_m_s2: (3,) IMU specific force in R (reads +g on z when level and still).
        lidar: The newest sweep if one completed since the previous read, else None.
    """

    t_s: float
    joint_positions_rad: np.ndarray = field(default_factory=_zeros)
    joint_velocities_rad_s: np.ndarray = field(default_factory=_zeros)
    joint_torques_nm: np.ndarray = field(default_factory=_zeros)
    motor_currents_a: np.ndarray = field(default_factory=_zeros)
    winding_temps_c: np.ndarray = field(default_factory=_zeros)
    wheel_wrenches_rover: np.ndarray = field(default_factory=lambda: np.zeros((N_LIMBS, 6)))
    gyro_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lidar: LidarScan | None = None


@dataclass
class JointCommand:
    """Joint targets for one control step.

    Attributes:
        limb_velocities_rad_s: (4, 3) hip/knee/ankle rate targets, or None to hold.
        limb_positions_rad: (4, 3) hip/knee/ankle position targets, or None. When both
            are given the position is tracked with the velocity as feed-forward.
        steer_angles_rad: (4,) steering angle targets.
        wheel_speeds_rad_s: (4,) wheel drive rate targets.
    """

    steer_angles_rad: np.ndarray = field(default_factory=lambda: np.zeros(N_LIMBS))
    wheel_speeds_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(N_LIMBS))
    limb_velocities_rad_s: np.ndarray | None = None
    limb_positions_rad: np.ndarray | None = None


@dataclass
class GroundTruth:
    """Simulator truth, for metrics only; never fed to the autonomy.

    Attributes:
        t_s: Time (s).
        world_from_rover: Pose of R in G.
        contacts_world: (4, 3) wheel contact points in G (m).
        in_contact: (4,) whether each wheel touches the terrain.
    """

    t_s: float
    world_from_rover: Pose
    contacts_world: np.ndarray
    in_contact: np.ndarray


@runtime_checkable
class RoverIO(Protocol):
    """A rover the engine can drive."""

    def read(self) -> SensorFrame: ...

    def command(self, cmd: JointCommand) -> None: ...

    def step(self, dt: float) -> None: ...
