"""Planar limb kinematics and the pre-generated lookup table of paper III-A.

Each limb moves its wheel contact in a plane parallel to the xz-plane of the rover frame R
(paper III-A): a hip bracket carries the limb sideways from the hip mount to the plane
``y = footprint_y``; hip pitch and knee pitch (axes along R's y) place the ankle; the ankle
pitch keeps the steering axis vertical in R, so the wheel centre sits one steering link
below the ankle and the contact one wheel radius below that.

Angles follow pybullet's right-handed rotation about +y. At zero angles every link hangs
straight down. A link with absolute angle ``theta`` points along ``(-sin theta, -cos theta)``
in (x, z). The knee is bent up and outwards: forwards on the front limbs, backwards on the
rear ones. Units: m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import RoverSpec

TABLE_SAMPLES = 241
"""Contact heights in the lookup table, evenly spaced over the stroke plus a margin."""


def knee_sides(spec: RoverSpec) -> np.ndarray:
    """(4,) +1 for limbs whose knee points forward (front), -1 backward (rear)."""
    return np.where(spec.footprint_array[:, 0] >= 0.0, 1.0, -1.0)


def ankle_offset_m(spec: RoverSpec) -> float:
    """Vertical distance from the ankle joint down to the wheel contact (m)."""
    return spec.steering_link_m + spec.wheel_radius_m


def planar_ik(
    spec: RoverSpec, limb: int, dx_m: np.ndarray | float, contact_z_m: np.ndarray | float
) -> np.ndarray:
    """Hip, knee and ankle angles putting limb ``limb``'s contact at (dx, z).

    Args:
        spec: Rover geometry.
        limb: Limb index 0..3 (limb number minus one).
        dx_m: Contact x in R minus the hip mount x (m).
        contact_z_m: Contact z in R (m).

    Returns:
        (..., 3) hip, knee, ankle angles (rad).

    Raises:
        InvalidInput: The contact is out of the limb's reach.
    """
    hip_z = spec.hip_array[limb, 2]
    ax = np.asarray(dx_m, dtype=float)
    az = np.asarray(contact_z_m, dtype=float) + ankle_offset_m(spec) - hip_z
    ax, az = np.broadcast_arrays(ax, az)
    l1, l2 = spec.upper_link_m, spec.lower_link_m
    d = np.hypot(ax, az)
    if np.any(d >= l1 + l2) or np.any(d <= abs(l1 - l2) + 1e-9):
        raise InvalidInput(
            f"limb {limb + 1} contact out of reach (ankle distance {float(np.max(d)):.3f} m, "
            f"links {l1} + {l2} m); keep contact z within the saturation limits"
        )
    theta_a = np.arctan2(-ax, -az)
    alpha = np.arccos(np.clip((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0, 1.0))
    side = knee_sides(spec)[limb]
    theta1 = theta_a - side * alpha
    kx = -l1 * np.sin(theta1)
    kz = -l1 * np.cos(theta1)
    theta12 = np.arctan2(-(ax - kx), -(az - kz))
    return np.stack([theta1, theta12 - theta1, -theta12], axis=-1)


def planar_fk(spec: RoverSpec, limb: int, q: np.ndarray) -> np.ndarray:
    """Contact (dx, z) in R of limb ``limb`` from hip and knee angles.

    Args:
        spec: Rover geometry.
        limb: Limb index 0..3.
        q: (..., >=2) joint angles; hip and knee are used (the ankle is assumed to keep the
            steering axis vertical).

    Returns:
        (..., 2) contact x relative to the hip mount, and contact z in R (m).
    """
    q = np.asarray(q, dtype=float)
    t1 = q[..., 0]
    t12 = q[..., 0] + q[..., 1]
    x = -spec.upper_link_m * np.sin(t1) - spec.lower_link_m * np.sin(t12)
    z = (
        spec.hip_array[limb, 2]
        - spec.upper_link_m * np.cos(t1)
        - spec.lower_link_m * np.cos(t12)
        - ankle_offset_m(spec)
    )
    return np.stack([x, z], axis=-1)


def contact_heights_m(spec: RoverSpec, limb_q: np.ndarray) -> np.ndarray:
    """(4,) contact z in R from the (4, >=2) limb joint encoder angles (m)."""
    q = np.asarray(limb_q, dtype=float)
    t1 = q[:, 0]
    t12 = q[:, 0] + q[:, 1]
    return (spec.hip_array[:, 2] - spec.upper_link_m * np.cos(t1)
            - spec.lower_link_m * np.cos(t12) - ankle_offset_m(spec))


@dataclass(frozen=True)
class LimbLookupTable:
    """Pre-generated planar IK per limb over contact height, contact x fixed at the footprint.

    Attributes:
        z_m: (S,) contact heights in R, increasing (m).
        q_rad: (4, S, 3) hip, knee, ankle angles at each height.
        dq_dz: (4, S, 3) derivative of the angles with contact height (rad/m).
    """

    z_m: np.ndarray
    q_rad: np.ndarray
    dq_dz: np.ndarray

    @staticmethod
    def build(spec: RoverSpec, margin_m: float = 0.03, samples: int = TABLE_SAMPLES) -> LimbLookupTable:
        """Tabulate the IK from max extension to min retraction, widened by ``margin_m``."""
        if samples < 3:
            raise InvalidInput(f"lookup table needs at least 3 samples, got {samples}")
        z = np.linspace(
            spec.contact_z_max_extension_m - margin_m,
            spec.contact_z_min_retraction_m + margin_m,
            samples,
        )
        dx = spec.footprint_array[:, 0] - spec.hip_array[:, 0]
        q = np.stack([planar_ik(spec, i, dx[i], z) for i in range(4)])
        dq = np.gradient(q, z, axis=1)
        return LimbLookupTable(z_m=z, q_rad=q, dq_dz=dq)

    def angles(self, contact_z_m: np.ndarray) -> np.ndarray:
        """(4, 3) joint angles for per-limb contact heights (4,) in R, interpolated."""
        return self._interp(self.q_rad, contact_z_m)

    def _interp(self, values: np.ndarray, contact_z_m: np.ndarray) -> np.ndarray:
        """Linear interpolation of (4, S, 3) tabulated values at per-limb heights (4,)."""
        z = np.clip(np.asarray(contact_z_m, dtype=float), self.z_m[0], self.z_m[-1])
        step = self.z_m[1] - self.z_m[0]
        k = np.minimum(((z - self.z_m[0]) / step).astype(int), len(self.z_m) - 2)
        w = ((z - self.z_m[k]) / step)[:, None]
        rows = np.arange(4)
        return values[rows, k] * (1.0 - w) + values[rows, k + 1] * w

    def joint_rates(self, contact_z_m: np.ndarray, vz_mps: np.ndarray) -> np.ndarray:
        """(4, 3) joint rates moving each contact vertically at vz (4,) m/s in R."""
        return self._interp(self.dq_dz, contact_z_m) * np.asarray(vz_mps, dtype=float)[:, None]

    def nominal_angles(self, spec: RoverSpec) -> np.ndarray:
        """(4, 3) joint angles with every contact at the nominal height."""
        return self.angles(np.full(4, spec.contact_z_nominal_m))
