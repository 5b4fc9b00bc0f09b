"""Wheel-leg-inertial motion prior between LiDAR sweeps: gyro rotation + wheel and limb encoders.

Between two sweeps every SensorFrame adds a rotation ``dR`` from the gyro (R's body rate) and
a translation in R from the encoders, taking each wheel's contact point as fixed on the
ground apart from its rolling: with ``c`` / ``c'`` the contact in R before / after (limb
forward kinematics, paper III-A) and ``s h`` the wheel travel ``r * d(angle)`` along its
steering direction h (horizontal in R), the body moved by ``t = c + s h - Rz(dpsi) c'``
(dpsi the gyro's yaw increment), averaged over the four wheels. So the active suspension's
limb motion (the body rising or falling on its legs, contacts shifting in x) is part of the
prior, not unmodelled motion the prior claims (with a 2 mm sigma) did not happen. The result is ``prev_from_cur`` (4x4,
R at the previous sweep to R now) with a 6x6 covariance in the (rotation, translation)
tangent order.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.limb_kinematics import ankle_offset_m
from server.autonomy.localization.se3 import so3_exp
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import RoverSpec

STEER, WHEEL = 3, 4  # joint columns in SensorFrame.joint_positions_rad

ROT_SIGMA_RAD_PER_S = 0.002
"""Gyro yaw uncertainty growth (noise plus bias), rad per second."""
TILT_SIGMA_RAD_PER_S = 0.02
"""Gyro roll and pitch uncertainty growth, rad per second. Larger than the yaw's: on the
PyBullet rover the gyro is a point sample of a body that vibrates on its contacts, so
its integral drifts by degrees in 10 s (site 2); roll and pitch are what scan
registration to ground constrains best, so they follow the LiDAR."""
SLIP_SIGMA = 0.05
"""Relative uncertainty of the wheel travel along the ground (slip, wheel radius)."""
Z_SIGMA_PER_M = 0.3
"""Wheels say nothing about height change: loose prior on z per metre driven."""
STROKE_MARGIN_M = 0.1
"""Contact heights this far outside the limb stroke are taken as invalid encoder readings."""
LIMB_SIGMA = 0.1
"""Relative uncertainty of the contact motion from limb kinematics (link lengths, the
contact point moving round the wheel rim as the fork tilts)."""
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
        self._last_c: np.ndarray | None = None
        self.reset()

    def reset(self) -> None:
        """Start a new interval at the current sweep."""
        self.prev_from_cur = np.eye(4)
        self.elapsed_s = 0.0
        self.travel_m = 0.0
        self.limb_m = 0.0

    def add(self, frame: SensorFrame, dt_s: float) -> None:
        """Fold one frame (gyro over ``dt_s``, wheel and limb encoder increments) in."""
        step = np.eye(4)
        step[:3, :3] = so3_exp(np.asarray(frame.gyro_rad_s, dtype=float) * dt_s)
        q = np.asarray(frame.joint_positions_rad, dtype=float)
        contacts = self.contacts_rover(q) if q.shape == (4, 5) else None
        if self.use_wheels and self._last_q is not None and contacts is not None \
                and self._last_c is not None:
            s = self.spec.wheel_radius_m * (q[:, WHEEL] - self._last_q[:, WHEEL])
            steer = q[:, STEER]
            roll = np.stack([s * np.cos(steer), s * np.sin(steer), np.zeros(4)], axis=1)
            # Yaw only: the body's roll and pitch rate about the contacts is left to the
            # LiDAR (on rough ground the contacts slide round the rims as the body tilts).
            dpsi = float(frame.gyro_rad_s[2]) * dt_s
            c, si = np.cos(dpsi), np.sin(dpsi)
            yawed = contacts @ np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]]).T
            moved = self._last_c + roll - yawed
            step[:3, 3] = moved.mean(axis=0)
            self.travel_m += float(np.hypot(*roll[:, :2].mean(axis=0)))
            self.limb_m += float(np.mean(np.linalg.norm(contacts - self._last_c, axis=1)))
        if contacts is not None:
            self._last_q = q.copy()
            self._last_c = contacts
        self.prev_from_cur = self.prev_from_cur @ step
        self.elapsed_s += dt_s

    def contacts_rover(self, joints_rad: np.ndarray) -> np.ndarray:
        """(4, 3) wheel contact points in R (m) from the (4, 5) joint encoder angles.

        Hip and knee pitch place each contact in its limb's xz-plane (the ankle keeps the
        steering axis vertical). Angles that put a contact out of the limb's stroke (e.g.
        all zeros from a drive without limb encoders) fall back to the nominal footprint.
        """
        sp = self.spec
        t1 = joints_rad[:, 0]
        t12 = joints_rad[:, 0] + joints_rad[:, 1]
        x = sp.hip_array[:, 0] - sp.upper_link_m * np.sin(t1) - sp.lower_link_m * np.sin(t12)
        z = sp.hip_array[:, 2] - sp.upper_link_m * np.cos(t1) - sp.lower_link_m * np.cos(t12) \
            - ankle_offset_m(sp)
        fp = sp.footprint_array
        out = np.column_stack([fp[:, 0], fp[:, 1], np.full(4, sp.contact_z_nominal_m)])
        lo = sp.contact_z_max_extension_m - STROKE_MARGIN_M
        hi = sp.contact_z_min_retraction_m + STROKE_MARGIN_M
        valid = (z >= lo) & (z <= hi)
        out[valid, 0] = x[valid]
        out[valid, 2] = z[valid]
        return out

    def covariance(self) -> np.ndarray:
        """6x6 covariance (rotation rad^2, translation m^2) of ``prev_from_cur``."""
        rot = (ROT_SIGMA_RAD_PER_S * self.elapsed_s + 1e-5) ** 2
        tilt = (TILT_SIGMA_RAD_PER_S * self.elapsed_s + 1e-5) ** 2
        if self.use_wheels:
            xy = (SLIP_SIGMA * self.travel_m + LIMB_SIGMA * self.limb_m + 2e-4) ** 2
            z = (Z_SIGMA_PER_M * self.travel_m + LIMB_SIGMA * self.limb_m + 2e-3) ** 2
        else:
            xy = z = CONST_VEL_SIGMA_M**2
        return np.diag([tilt, tilt, rot, xy, xy, z])
