"""The ground the rover stands on, for planning on its own LiDAR map (local-only navigation).

The LiDAR's lowest beam points ``-elevation_min_deg`` below the horizon, so a disk of
radius ``lidar_blind_radius_m`` around the rover returns nothing: on a local-only map
(paper Table I "Local") the rover cannot settle its own pose, nor plan the first metre of
any path. What the rover does know there is its stance: its four wheels rest on the
ground. ``fill_stance_ground`` writes the plane through the four wheel contacts into the
columns of that disk that hold no LiDAR return (an OCCUPIED shell voxel and the signed
distance to the plane); observed columns are left as they are, so anything the LiDAR saw
from farther away still counts. This is an assumption, stated: within the blind disk the
ground is taken to continue the stance plane. Frames: G (z up), metres.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from server.autonomy.rover_spec import RoverSpec
from server.autonomy.sdf_lookup import FREE_STATE, OCCUPIED_STATE, UNOBSERVED_STATE
from server.autonomy.transforms import Pose


def lidar_blind_radius_m(spec: RoverSpec) -> float:
    """Radius (m, from R's origin) of the ground disk the LiDAR cannot see at nominal stance.

    The lowest beam meets flat ground at (mount height above the contacts) / tan(-elev_min)
    from the sensor; the sensor sits ``hypot(mount x, mount y)`` from R's origin.
    """
    mx, my, mz = spec.lidar.mount_in_rover_m
    height = mz - spec.contact_z_nominal_m
    return height / math.tan(math.radians(-spec.lidar.elevation_min_deg)) + math.hypot(mx, my)


def stance_plane(world_from_rover: Pose, spec: RoverSpec) -> tuple[float, float, float]:
    """(a, b, c) of the plane z = a + b x + c y through the four nominal wheel contacts in G."""
    fp = spec.footprint_array  # (4, 2) in R
    pts_r = np.column_stack([fp, np.full(4, spec.contact_z_nominal_m)])
    m = world_from_rover.matrix()
    pts = pts_r @ m[:3, :3].T + m[:3, 3]
    design = np.column_stack([np.ones(4), pts[:, 0], pts[:, 1]])
    coef, *_ = np.linalg.lstsq(design, pts[:, 2], rcond=None)
    return float(coef[0]), float(coef[1]), float(coef[2])


def fill_stance_ground(terrain_map: Any, world_from_rover: Pose, spec: RoverSpec,
                       radius_m: float | None = None) -> Any:
    """A copy of ``terrain_map`` with the stance plane in the unobserved columns near R.

    Args:
        terrain_map: A TerrainMap (fields sdf, state, origin, resolution_m, truncation_m).
        world_from_rover: The rover's pose estimate (R in G).
        spec: Rover numbers (footprint, nominal contact height, LiDAR).
        radius_m: Disk radius around R's origin (m); default ``lidar_blind_radius_m``
            plus one wheel radius.

    Returns:
        The new map (the input is unchanged); the input itself when no column changes.
    """
    if radius_m is None:
        radius_m = lidar_blind_radius_m(spec) + spec.wheel_radius_m
    res = float(terrain_map.resolution_m)
    origin = np.asarray(terrain_map.origin, dtype=float)
    shape = np.asarray(terrain_map.sdf.shape)
    x0, y0 = float(world_from_rover.x), float(world_from_rover.y)
    lo = np.clip(np.floor((np.array([x0, y0]) - radius_m - origin[:2]) / res).astype(int), 0, shape[:2])
    hi = np.clip(np.ceil((np.array([x0, y0]) + radius_m - origin[:2]) / res).astype(int) + 1, 0, shape[:2])
    if np.any(hi <= lo):
        return terrain_map
    xs = origin[0] + res * np.arange(lo[0], hi[0])
    ys = origin[1] + res * np.arange(lo[1], hi[1])
    zs = origin[2] + res * np.arange(shape[2])
    state = terrain_map.state[lo[0]:hi[0], lo[1]:hi[1], :]
    inside = np.hypot(xs[:, None] - x0, ys[None, :] - y0) <= radius_m
    blind = inside & ~(state == OCCUPIED_STATE).any(axis=2)
    if not blind.any():
        return terrain_map
    a, b, c = stance_plane(world_from_rover, spec)
    plane_z = a + b * xs[:, None] + c * ys[None, :]
    # Signed distance to the plane along its normal, truncated as the map's field is.
    norm = math.sqrt(1.0 + b * b + c * c)
    trunc = float(terrain_map.truncation_m)
    d = np.clip((zs[None, None, :] - plane_z[:, :, None]) / norm, -trunc, trunc)
    out = copy.copy(terrain_map)
    out.sdf = terrain_map.sdf.copy()
    out.state = terrain_map.state.copy()
    sdf_block = out.sdf[lo[0]:hi[0], lo[1]:hi[1], :]  # views: writes go to out
    st_block = out.state[lo[0]:hi[0], lo[1]:hi[1], :]
    d_cols = d[blind].astype(out.sdf.dtype)  # (K, nz) for the K blind columns
    sdf_block[blind] = np.minimum(sdf_block[blind], d_cols)
    s = st_block[blind]
    s[np.abs(d_cols) <= 0.5 * res] = OCCUPIED_STATE
    s[(d_cols > 0.5 * res) & (s == UNOBSERVED_STATE)] = FREE_STATE
    st_block[blind] = s
    meta = dict(getattr(terrain_map, "metadata", {}) or {})
    meta["stance_ground"] = {"x": x0, "y": y0, "radius_m": float(radius_m),
                             "columns": int(blind.sum()), "plane": [a, b, c]}
    out.metadata = meta
    return out
