"""A user's point cloud (PLY, PCD or XYZ, read with open3d) -> TerrainMap.

Frames: the cloud's coordinates are taken as G (z up), metres. Scanner origins can be given
per file (one (3,) position) or per point ((N, 3), e.g. a second cloud file with one origin
per point, or PLY/PCD attributes ``origin_x/origin_y/origin_z``). Without origins, free
space is inferred column by column: the ``carve_m`` above each column's top return is FREE.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.mapping.integrator import (
    IntegratorParams,
    VoxelIntegrator,
    build_map_from_rays,
    grid_for_points,
)
from server.autonomy.terrain_map import TerrainMap

CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz", ".xyzn", ".xyzrgb", ".pts")
ORIGIN_ATTRS = ("origin_x", "origin_y", "origin_z")


def load_point_cloud(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a cloud file; returns ``(points (N, 3) float64, origins (N, 3) or None)``.

    Non-finite points are dropped. Raises MapBuildError for a missing, unreadable or empty
    file, saying which.
    """
    p = Path(path)
    if not p.is_file():
        raise MapBuildError(f"point cloud {p} does not exist (or is not a file)")
    if p.suffix.lower() not in CLOUD_SUFFIXES:
        raise MapBuildError(
            f"point cloud {p} has an unsupported type {p.suffix!r}; use one of {CLOUD_SUFFIXES}"
        )
    try:
        pcd = o3d.t.io.read_point_cloud(p)
    except (RuntimeError, ValueError) as exc:
        raise MapBuildError(f"cannot read point cloud {p}: {exc}") from exc
    if "positions" not in pcd.point or pcd.point.positions.shape[0] == 0:
        raise MapBuildError(
            f"point cloud {p} is empty or unreadable (open3d found no points); check the file"
        )
    pts = pcd.point.positions.numpy().astype(np.float64).reshape(-1, 3)
    origins = None
    if all(a in pcd.point for a in ORIGIN_ATTRS):
        origins = np.column_stack([pcd.point[a].numpy().reshape(-1) for a in ORIGIN_ATTRS])
        origins = origins.astype(np.float64)
    good = np.all(np.isfinite(pts), axis=1)
    if origins is not None:
        good &= np.all(np.isfinite(origins), axis=1)
        origins = origins[good]
    pts = pts[good]
    if len(pts) == 0:
        raise MapBuildError(f"point cloud {p} has no finite points")
    return pts, origins


def build_map_from_cloud(
    points: np.ndarray,
    origins: np.ndarray | None = None,
    resolution_m: float = 0.05,
    truncation_m: float = 1.0,
    carve_m: float = 2.0,
    bounds_xy: tuple[float, float, float, float] | None = None,
    metadata: dict | None = None,
) -> TerrainMap:
    """Build a TerrainMap from a cloud, with or without scanner origins.

    Args:
        points: (N, 3) returns in G (m).
        origins: None, (3,) one scanner position, or (N, 3) one per point.
        resolution_m: Voxel edge (m).
        truncation_m: SDF truncation (m).
        carve_m: Free space carved before each return (with origins) or above each
            column's top return (without) (m).
        bounds_xy: (xmin, ymin, xmax, ymax) of the map (default: the cloud's extent).
        metadata: Copied into the map's metadata.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidInput(f"points must have shape (N, 3), got {pts.shape}")
    if len(pts) == 0:
        raise MapBuildError("the point cloud is empty: nothing to build a map from")
    meta = dict(metadata or {})
    if origins is not None:
        meta.setdefault("source", "cloud_with_origins")
        return build_map_from_rays(
            origins, pts, resolution_m, truncation_m, carve_m, bounds_xy, metadata=meta
        )
    meta.setdefault("source", "cloud_column_free_space")
    if not np.all(np.isfinite(pts)):
        raise InvalidInput("points contain NaN or inf")
    params = IntegratorParams(resolution_m=resolution_m, truncation_m=truncation_m, carve_m=carve_m)
    params.validate()
    integ = VoxelIntegrator(grid_for_points(pts, params, bounds_xy), params)
    integ.add_returns(pts)
    return integ.finish(meta, column_free_m=carve_m)


def load_cloud_origins(spec: str) -> np.ndarray:
    """Origins from a CLI string: ``"x,y,z"`` (one scanner) or a cloud file (one per point)."""
    parts = spec.split(",")
    if len(parts) == 3:
        try:
            return np.array([float(v) for v in parts])
        except ValueError:
            pass
    pts, _ = load_point_cloud(spec)
    return pts
