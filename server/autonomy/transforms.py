"""SE(3) poses and rotations. Quaternions are (w, x, y, z); world frame G is z-up.

Name transforms by frame: ``world_from_rover`` maps points in R into G.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices from unit quaternions (w, x, y, z); (..., 4) -> (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) with w >= 0 from rotation matrices (..., 3, 3)."""
    m = np.asarray(m, dtype=float)
    t = np.trace(m, axis1=-2, axis2=-1)
    # Shepperd's method, vectorised by choosing the largest pivot per element.
    cands = np.stack(
        [
            t,
            m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
            -m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
            -m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
        ],
        axis=-1,
    )
    k = np.argmax(cands, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    r = np.sqrt(np.maximum(1.0 + np.take_along_axis(cands, k[..., None], -1)[..., 0], 1e-12))
    s = 0.5 / r
    c0 = k == 0
    c1 = k == 1
    c2 = k == 2
    c3 = k == 3
    q[c0] = np.stack(
        [0.5 * r[c0], (m[c0, 2, 1] - m[c0, 1, 2]) * s[c0], (m[c0, 0, 2] - m[c0, 2, 0]) * s[c0],
         (m[c0, 1, 0] - m[c0, 0, 1]) * s[c0]], axis=-1)
    q[c1] = np.stack(
        [(m[c1, 2, 1] - m[c1, 1, 2]) * s[c1], 0.5 * r[c1], (m[c1, 0, 1] + m[c1, 1, 0]) * s[c1],
         (m[c1, 0, 2] + m[c1, 2, 0]) * s[c1]], axis=-1)
    q[c2] = np.stack(
        [(m[c2, 0, 2] - m[c2, 2, 0]) * s[c2], (m[c2, 0, 1] + m[c2, 1, 0]) * s[c2], 0.5 * r[c2],
         (m[c2, 1, 2] + m[c2, 2, 1]) * s[c2]], axis=-1)
    q[c3] = np.stack(
        [(m[c3, 1, 0] - m[c3, 0, 1]) * s[c3], (m[c3, 0, 2] + m[c3, 2, 0]) * s[c3],
         (m[c3, 1, 2] + m[c3, 2, 1]) * s[c3], 0.5 * r[c3]], axis=-1)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rpy_to_matrix(
    roll: np.ndarray | float, pitch: np.ndarray | float, yaw: np.ndarray | float
) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), broadcast over inputs (rad) -> (..., 3, 3)."""
    roll, pitch, yaw = np.broadcast_arrays(
        np.asarray(roll, float), np.asarray(pitch, float), np.asarray(yaw, float)
    )
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    m = np.empty(roll.shape + (3, 3))
    m[..., 0, 0] = cy * cp
    m[..., 0, 1] = cy * sp * sr - sy * cr
    m[..., 0, 2] = cy * sp * cr + sy * sr
    m[..., 1, 0] = sy * cp
    m[..., 1, 1] = sy * sp * sr + cy * cr
    m[..., 1, 2] = sy * sp * cr - cy * sr
    m[..., 2, 0] = -sp
    m[..., 2, 1] = cp * sr
    m[..., 2, 2] = cp * cr
    return m


def matrix_to_rpy(m: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) in rad from rotation matrices (..., 3, 3) -> (..., 3)."""
    m = np.asarray(m, dtype=float)
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    pitch = np.arcsin(np.clip(-m[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Pose:
    """An SE(3) pose: position (m) and unit quaternion (w, x, y, z).

    As JSON it has named fields ``x, y, z, qw, qx, qy, qz`` (never a bare array).
    """

    x: float
    y: float
    z: float
    qw: float = 1.0
    qx: float = 0.0
    qy: float = 0.0
    qz: float = 0.0

    @staticmethod
    def from_matrix(world_from_body: np.ndarray) -> Pose:
        """From a 4x4 homogeneous transform."""
        t = np.asarray(world_from_body, dtype=float)
        q = matrix_to_quat(t[:3, :3])
        return Pose(float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), *map(float, q))

    @staticmethod
    def from_xyz_rpy(x: float, y: float, z: float, roll: float, pitch: float, yaw: float) -> Pose:
        t = np.eye(4)
        t[:3, :3] = rpy_to_matrix(roll, pitch, yaw)
        t[:3, 3] = (x, y, z)
        return Pose.from_matrix(t)

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    @property
    def quat_wxyz(self) -> np.ndarray:
        return np.array([self.qw, self.qx, self.qy, self.qz])

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous transform world_from_body."""
        t = np.eye(4)
        t[:3, :3] = quat_to_matrix(self.quat_wxyz)
        t[:3, 3] = self.position
        return t

    def rpy(self) -> tuple[float, float, float]:
        r, p, y = matrix_to_rpy(quat_to_matrix(self.quat_wxyz))
        return float(r), float(p), float(y)

    @property
    def yaw(self) -> float:
        return self.rpy()[2]

    def to_dict(self) -> dict[str, float]:
        return {"x": self.x, "y": self.y, "z": self.z, "qw": self.qw, "qx": self.qx,
                "qy": self.qy, "qz": self.qz}

    @staticmethod
    def from_dict(d: dict[str, float]) -> Pose:
        return Pose(float(d["x"]), float(d["y"]), float(d["z"]), float(d.get("qw", 1.0)),
                    float(d.get("qx", 0.0)), float(d.get("qy", 0.0)), float(d.get("qz", 0.0)))
