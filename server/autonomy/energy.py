"""Energy bookkeeping of paper eq. (2); the hotel load (computing, sensing) is kept apart.

eq. (2):  eta = sum_m sum_j (I_jm^2 w_j + I_jm k_emf,j N_j omega_jm) dt_m / distance

with I the motor current (A), w the winding resistance (ohm), k_emf the back-emf constant
(V s/rad), N the gear ratio and omega the joint rate (rad/s; N omega is the motor rate).
Joint arrays are (4, 5): limbs 1..4, joints in JOINT_NAMES order (hip, knee, ankle, steer,
wheel). Energies in J.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.energy_breakdown import EnergyBreakdown
from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import N_JOINTS, N_LIMBS, SensorFrame
from server.autonomy.rover_spec import MotorSpec, RoverSpec


def joint_motors(spec: RoverSpec) -> list[MotorSpec]:
    """The motor behind each joint of a limb, in JOINT_NAMES order."""
    return [spec.limb_motor, spec.limb_motor, spec.limb_motor, spec.steering_motor, spec.drive_motor]


def motor_constants(spec: RoverSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(4, 5) arrays of winding resistance (ohm), back-emf constant (V s/rad) and gear ratio."""
    motors = joint_motors(spec)
    r = np.tile([m.resistance_ohm for m in motors], (N_LIMBS, 1))
    k = np.tile([m.k_emf_vs_per_rad for m in motors], (N_LIMBS, 1))
    n = np.tile([m.gear_ratio for m in motors], (N_LIMBS, 1))
    return r, k, n


def joint_power_w(spec: RoverSpec, currents_a: np.ndarray, joint_rates_rad_s: np.ndarray) -> np.ndarray:
    """(4, 5) electrical power per joint, the summand of eq. (2) (W)."""
    i = np.asarray(currents_a, dtype=float)
    w = np.asarray(joint_rates_rad_s, dtype=float)
    if i.shape != (N_LIMBS, N_JOINTS) or w.shape != (N_LIMBS, N_JOINTS):
        raise InvalidInput(f"currents and joint rates must be (4, 5), got {i.shape} and {w.shape}")
    r, k, n = motor_constants(spec)
    return i * i * r + i * k * n * w


class EnergyMeter:
    """Accumulates eq. (2) per joint, and the hotel load separately; ``breakdown`` splits
    the same energy by activity, joint group and term (``server.autonomy.energy_breakdown``).

    Args:
        spec: Rover motors and hotel load.
    """

    def __init__(self, spec: RoverSpec) -> None:
        self.spec = spec
        self.per_joint_j = np.zeros((N_LIMBS, N_JOINTS))
        self.hotel_j = 0.0
        self.elapsed_s = 0.0
        r, k, n = motor_constants(spec)
        self.breakdown = EnergyBreakdown(r, k * n)

    def add(self, frame: SensorFrame, dt: float, activity: str = "unlabelled") -> float:
        """Add one time step of length ``dt`` (s) at the frame's currents and joint rates,
        spent in ``activity`` (the navigator's tick phase, for the breakdown).

        Returns:
            The joint energy added in this step (J).

        Raises:
            InvalidInput: dt is negative or not finite.
        """
        if not np.isfinite(dt) or dt < 0.0:
            raise InvalidInput(f"EnergyMeter.add needs a finite dt >= 0 s, got {dt}")
        de = joint_power_w(self.spec, frame.motor_currents_a, frame.joint_velocities_rad_s) * dt
        self.breakdown.add(activity, frame.motor_currents_a, frame.joint_velocities_rad_s, dt)
        self.per_joint_j += de
        self.hotel_j += self.spec.hotel_load_w * dt
        self.elapsed_s += dt
        return float(de.sum())

    @property
    def total_j(self) -> float:
        """Eq. (2) numerator: joint energy summed over joints and time (J), no hotel load."""
        return float(self.per_joint_j.sum())

    def kj_per_m(self, distance_m: float) -> float:
        """Energy efficiency eta of eq. (2) in kJ/m (NaN when nothing was driven)."""
        if distance_m <= 1e-6:
            return float("nan")
        return self.total_j / 1000.0 / distance_m
