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
