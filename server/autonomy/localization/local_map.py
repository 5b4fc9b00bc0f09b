"""Rolling-window local map: recent keyframe scans integrated into a TerrainMap.

The map is built with the same ray integrator as the global map
(``server.autonomy.mapping.build_map_from_rays``): each keyframe is a station at the LiDAR
origin, its returns are rays. Keyframe poses are the pose graph's latest estimates, so the
map follows loop closures and global corrections. It is rebuilt lazily, only when asked
for after a new keyframe. Frames: G world, R rover; metres.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

import numpy as np
import small_gicp

from server.autonomy.localization.se3 import transform_points
from server.autonomy.mapping.integrator import build_map_from_rays

if TYPE_CHECKING:
    from server.autonomy.terrain_map import TerrainMap

LOCAL_MAP_DOWNSAMPLE_M = 0.05
"""Keyframe scans are voxel-downsampled to this before storage (half the map voxel)."""


class LocalMapWindow:
    """The last ``max_keyframes`` keyframe scans, and the TerrainMap built from them.

    Args:
        mount_in_rover_m: LiDAR origin in R (m): the ray origin of every return.
        max_keyframes: Window length.
        resolution_m: Voxel edge of the built map (m).
        radius_m: Returns farther than this from their keyframe are not stored (m).
    """

    def __init__(self, mount_in_rover_m: tuple[float, float, float], max_keyframes: int,
                 resolution_m: float, radius_m: float = 15.0) -> None:
        self.mount = np.asarray(mount_in_rover_m, dtype=np.float64)
        self.resolution_m = float(resolution_m)
        self.radius_m = float(radius_m)
        self._frames: deque[tuple[int, np.ndarray]] = deque(maxlen=max(int(max_keyframes), 1))
        self._cache: TerrainMap | None = None
        self._cache_key: tuple[tuple[int, ...], int] = ((), 0)

    def add(self, key: int, points_rover: np.ndarray) -> None:
        """Store keyframe ``key``'s scan (N, 3) in R (range-cropped, full resolution)."""
        near = np.linalg.norm(points_rover[:, :2], axis=1) <= self.radius_m
        pts = np.asarray(points_rover[near], dtype=np.float64)
        if len(pts):
            pts = np.asarray(small_gicp.voxelgrid_sampling(pts, LOCAL_MAP_DOWNSAMPLE_M)
                             .points())[:, :3].copy()
        self._frames.append((key, pts))

    @property
    def keys(self) -> list[int]:
        return [k for k, _ in self._frames]

    def build(self, keyframe_poses: dict[int, np.ndarray],
              metadata: dict[str, object] | None = None) -> TerrainMap | None:
        """The TerrainMap of the window with keyframes at ``keyframe_poses`` (world_from_rover).

        Returns None when the window holds no points. Cached until the keys or poses change.
        """
        frames = [(k, p) for k, p in self._frames if k in keyframe_poses and len(p)]
        if not frames:
            return None
        stacked = np.round(np.stack([keyframe_poses[k] for k, _ in frames]), 3)
        key = (tuple(k for k, _ in frames), hash(stacked.tobytes()))
        if self._cache is not None and key == self._cache_key:
            return self._cache
        origins = np.stack([transform_points(keyframe_poses[k], self.mount[None])[0]
                            for k, _ in frames])
        points = np.concatenate([transform_points(keyframe_poses[k], p) for k, p in frames])
        index = np.concatenate([np.full(len(p), i, dtype=np.int64)
                                for i, (_, p) in enumerate(frames)])
        centre = origins[-1]
        r = self.radius_m
        bounds = (float(centre[0] - r), float(centre[1] - r), float(centre[0] + r),
                  float(centre[1] + r))
        inside = ((points[:, 0] >= bounds[0]) & (points[:, 0] <= bounds[2])
                  & (points[:, 1] >= bounds[1]) & (points[:, 1] <= bounds[3]))
        meta = {"kind": "local", "keyframes": len(frames), **(metadata or {})}
        self._cache = build_map_from_rays(origins, points[inside], resolution_m=self.resolution_m,
                                          bounds_xy=bounds, station_index=index[inside],
                                          metadata=meta)
        self._cache_key = key
        return self._cache
