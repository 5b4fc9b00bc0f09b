"""Wheel-inertial motion prior between LiDAR sweeps: gyro rotation + wheel-encoder travel.

Between two sweeps every SensorFrame adds a rotation from the gyro (R's body rate) and a
planar translation in R from the wheel encoders: each wheel's travel ``r * d(angle)`` along
its steering direction, less the part explained by the yaw rate at its footprint position,
averaged over the four wheels. The result is ``prev_from_cur`` (4x4, R at the previous sweep
to R now) with a 6x6 covariance in the (rotation, translation) tangent order.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.localization.se3 import so3_exp
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import RoverSpec

STEER, WHEEL = 3, 4  # joint columns in SensorFrame.joint_positions_rad

ROT_SIGMA_RAD_PER_S = 0.002
"""Gyro rotation uncertainty growth (noise plus bias), rad per second."""
SLIP_SIGMA = 0.05
"""Relative uncertainty of the wheel travel along the ground (slip, wheel radius)."""
Z_SIGMA_PER_M = 0.3
"""Wheels say nothing about height change: loose prior on z per metre driven."""
CONST_VEL_SIGMA_M = 0.03
"""Translation uncertainty per sweep without wheel encoders (constant velocity)."""


class MotionPrior:
    """Integrates gyro and wheel encoders between sweeps.

    Args:
        spec: Wheel radius and footprint (wheel positions in R).
        use_wheels: Use the encoders; if False only the gyro is integrated and the caller
            predicts translation by constant velocity.
    """

    def __init__(self, spec: RoverSpec, use_wheels: bool = True) -> None:
        self.spec = spec
        self.use_wheels = use_wheels
        self._last_t: float | None = None
        self._last_q: np.ndarray | None = None
        self.reset()

    def reset(self) -> None:
        """Start a new interval at the current sweep."""
        self.prev_from_cur = np.eye(4)
        self.elapsed_s = 0.0
        self.travel_m = 0.0

    def add(self, frame: SensorFrame, dt_s: float) -> None:
        """Fold one frame (gyro over ``dt_s`` and encoder increments) into the interval."""
        step = np.eye(4)
        step[:3, :3] = so3_exp(np.asarray(frame.gyro_rad_s, dtype=float) * dt_s)
        q = np.asarray(frame.joint_positions_rad, dtype=float)
        if self.use_wheels and self._last_q is not None and q.shape == (4, 5):
            dphi = q[:, WHEEL] - self._last_q[:, WHEEL]
            steer = q[:, STEER]
            s = self.spec.wheel_radius_m * dphi
            dpsi = float(frame.gyro_rad_s[2]) * dt_s
            fp = self.spec.footprint_array
            dx = float(np.mean(s * np.cos(steer) + dpsi * fp[:, 1]))
            dy = float(np.mean(s * np.sin(steer) - dpsi * fp[:, 0]))
            step[:2, 3] = (dx, dy)
            self.travel_m += float(np.hypot(dx, dy))
        if q.shape == (4, 5):
            self._last_q = q.copy()
        self.prev_from_cur = self.prev_from_cur @ step
        self.elapsed_s += dt_s

    def covariance(self) -> np.ndarray:
        """6x6 covariance (rotation rad^2, translation m^2) of ``prev_from_cur``."""
        rot = (ROT_SIGMA_RAD_PER_S * self.elapsed_s + 1e-5) ** 2
        if self.use_wheels:
            xy = (SLIP_SIGMA * self.travel_m + 2e-4) ** 2
            z = (Z_SIGMA_PER_M * self.travel_m + 2e-3) ** 2
        else:
            xy = z = CONST_VEL_SIGMA_M**2
        return np.diag([rot, rot, rot, xy, xy, z])
