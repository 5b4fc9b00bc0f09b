"""Directional overhang hazards from ESDF gradients (paper II-C).

Settling places each wheel on the top-most surface under it, so a wheel that rolls from the
ground towards an undercut plate is "settled" on the plate's top the moment its centre
crosses the lip. Physically the wheel drives into the gap under the lip and gets stuck.

For each wheel and each step k-1 -> k of a motion (poses in driving order), when the
wheel's contact rises, we probe the space the wheel sweeps as it moves in the rover's
direction of travel at its old height: points at the wheel's new (x, y), from just above
its old contact up to just below its new contact, and up to one wheel radius ahead. A probe that is observed free space and
whose ESDF gradient points down (the nearest surface is *above* it) is a voxel under an
overhang: the wheel would drive under it. The check is directional by construction:
driving the same segment the other way turns the rise into a drop and nothing is probed,
so settling alone decides (e.g. climbing onto the plate by its ramp and leaving it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.autonomy.sdf_lookup import UNOBSERVED_STATE, SdfLookup


@dataclass(frozen=True)
class OverhangConfig:
    """Settings of the overhang test.

    Attributes:
        min_rise_m: Contact rise per step (m) below which no probing is done.
        probes: Probe points per rising wheel.
        free_margin_m: A probe counts as free when its ESDF distance exceeds this (m).
        down_cos: A probe is under an overhang when its unit gradient has z below -down_cos.
    """

    min_rise_m: float = 0.05
    probes: int = 6
    free_margin_m: float = 0.02
    down_cos: float = 0.5


def overhang_steps(
    lookup: SdfLookup,
    contacts_world: np.ndarray,
    wheel_radius_m: float,
    config: OverhangConfig | None = None,
    previous_contacts_world: np.ndarray | None = None,
) -> np.ndarray:
    """Flag the poses of a driven sequence whose arrival puts a wheel under an overhang.

    Args:
        lookup: The map's SdfLookup.
        contacts_world: (K, 4, 3) settled contacts in G of consecutive poses in driving order.
        wheel_radius_m: Wheel radius (RoverSpec); the probes cover the wheel's front half.
        config: Thresholds.
        previous_contacts_world: Optional (4, 3) contacts of the pose before the first one.

    Returns:
        (K,) bool, True where the step into pose k drives a wheel under an overhang.
    """
    cfg = config or OverhangConfig()
    c = np.asarray(contacts_world, dtype=float)
    k = c.shape[0]
    flags = np.zeros(k, dtype=bool)
    if previous_contacts_world is not None:
        c = np.concatenate([np.asarray(previous_contacts_world, float)[None], c], axis=0)
        shift = 1
    else:
        shift = 0
    if c.shape[0] < 2:
        return flags
    old, new = c[:-1], c[1:]  # (S, 4, 3)
    rise = new[..., 2] - old[..., 2]
    rising = rise > cfg.min_rise_m
    rising &= lookup.may_undercut(new[..., 0], new[..., 1])  # solid columns cannot hide a gap
    s_idx, w_idx = np.nonzero(rising)
    if s_idx.size == 0:
        return flags
    z0 = old[s_idx, w_idx, 2] + cfg.free_margin_m
    z1 = new[s_idx, w_idx, 2] - cfg.free_margin_m
    frac = np.linspace(0.0, 1.0, cfg.probes)
    zs = z0[:, None] + (z1 - z0)[:, None] * frac[None, :]  # (M, P)
    # Wheel's horizontal direction of travel; probe its front half (0, r/2, r ahead).
    dxy = new[s_idx, w_idx, :2] - old[s_idx, w_idx, :2]
    dxy = dxy / np.maximum(np.linalg.norm(dxy, axis=1, keepdims=True), 1e-9)
    ahead = np.array([0.0, 0.5, 1.0]) * wheel_radius_m  # (A,)
    pts = np.empty((zs.shape[0], ahead.size, zs.shape[1], 3))
    base_xy = new[s_idx, w_idx, :2][:, None, :] + dxy[:, None, :] * ahead[None, :, None]
    pts[..., 0] = base_xy[..., 0][:, :, None]
    pts[..., 1] = base_xy[..., 1][:, :, None]
    pts[..., 2] = zs[:, None, :]
    hazard = under_overhang(lookup, pts, cfg).reshape(len(s_idx), -1).any(axis=1)
    steps = s_idx[hazard] + 1 - shift
    flags[steps[steps >= 0]] = True
    return flags


def under_overhang(lookup: SdfLookup, points: np.ndarray, config: OverhangConfig | None = None) -> np.ndarray:
    """(...,) True where a point is observed free space whose nearest surface lies above it."""
    cfg = config or OverhangConfig()
    p = np.asarray(points, dtype=float)
    d = lookup.distance(p)
    g = lookup.gradient(p)
    norm = np.linalg.norm(g, axis=-1)
    gz = np.where(norm > 1e-9, g[..., 2] / np.maximum(norm, 1e-9), 0.0)
    seen = lookup.state(p) != UNOBSERVED_STATE
    return seen & (d > cfg.free_margin_m) & (gz < -cfg.down_cos)
