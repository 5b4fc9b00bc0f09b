"""Small SO(3)/SE(3) helpers on 3x3 rotations and 4x4 transforms (rad, m)."""

from __future__ import annotations

import numpy as np


def so3_exp(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (3,) in rad (Rodrigues)."""
    w = np.asarray(rotvec, dtype=np.float64)
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3)
    k = w / th
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(th) * kx + (1.0 - np.cos(th)) * kx @ kx


def rotvec(rot: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) in rad of a 3x3 rotation (inverse of so3_exp)."""
    r = np.asarray(rot, dtype=np.float64)
    th = rotation_angle(r)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if th < 1e-9:
        return 0.5 * w
    if np.pi - th < 1e-6:
        # Near pi: axis from the diagonal.
        axis = np.sqrt(np.maximum((np.diag(r) + 1.0) / 2.0, 0.0))
        i = int(np.argmax(axis))
        axis = r[:, i] + np.eye(3)[:, i]
        return th * axis / np.linalg.norm(axis)
    return th / (2.0 * np.sin(th)) * w


def rotation_angle(rot: np.ndarray) -> float:
    """Angle (rad, 0..pi) of a 3x3 rotation."""
    return float(np.arccos(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0)))


def inverse(t: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


def transform_points(t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to (N, 3) points."""
    return np.asarray(points) @ t[:3, :3].T + t[:3, 3]


def yaw_of(t: np.ndarray) -> float:
    """Heading (rad) of a 4x4 transform's x axis in the xy-plane."""
    return float(np.arctan2(t[1, 0], t[0, 0]))
