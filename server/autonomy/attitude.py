"""Roll and pitch of the rover frame R from the IMU: a small complementary filter.

The gyro (rad/s, in R) is integrated through the ZYX Euler-rate relation and blended with
the tilt the accelerometer's specific force (m/s^2, in R; +g on z when level) implies.
Roll is about R's x, pitch about R's y, both in rad, so that ``world_from_rover`` =
Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

import math

import numpy as np

from server.autonomy.errors import InvalidInput


def accel_tilt(accel_m_s2: np.ndarray) -> tuple[float, float]:
    """(roll, pitch) in rad implied by a specific-force reading in R."""
    ax, ay, az = (float(v) for v in accel_m_s2)
    roll = math.atan2(ay, az)
    pitch = math.atan2(-ax, math.hypot(ay, az))
    return roll, pitch


def rcga_from_rover(roll: float, pitch: float) -> np.ndarray:
    """Rotation R -> RCGA (the rover-centred gravity-aligned frame of paper Fig. 3)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return ry @ rx


class AttitudeFilter:
    """Complementary filter for roll and pitch.

    Args:
        time_constant_s: Blend time constant; the accelerometer corrects the integrated
            gyro over about this long (s).
    """

    def __init__(self, time_constant_s: float = 0.5) -> None:
        if not time_constant_s > 0.0:
            raise InvalidInput(f"attitude filter time constant must be > 0 s, got {time_constant_s}")
        self.time_constant_s = time_constant_s
        self.roll = 0.0
        self.pitch = 0.0
        self._initialised = False

    def update(self, gyro_rad_s: np.ndarray, accel_m_s2: np.ndarray, dt: float) -> tuple[float, float]:
        """Fold in one IMU sample taken ``dt`` seconds after the previous; returns (roll, pitch)."""
        roll_a, pitch_a = accel_tilt(accel_m_s2)
        if not self._initialised:
            self.roll, self.pitch = roll_a, pitch_a
            self._initialised = True
            return self.roll, self.pitch
        if dt <= 0.0:
            return self.roll, self.pitch
        p, q, r = (float(v) for v in gyro_rad_s)
        sr, cr = math.sin(self.roll), math.cos(self.roll)
        tp = math.tan(self.pitch)
        roll_g = self.roll + dt * (p + tp * (q * sr + r * cr))
        pitch_g = self.pitch + dt * (q * cr - r * sr)
        a = self.time_constant_s / (self.time_constant_s + dt)
        self.roll = a * roll_g + (1.0 - a) * roll_a
        self.pitch = a * pitch_g + (1.0 - a) * pitch_a
        return self.roll, self.pitch
