"""Save / load a TerrainMap: ``map.npz`` + ``metadata.json`` + ``surface.ply`` in one folder."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from server.autonomy.errors import MapBuildError
from server.autonomy.mapping.voxels import MapFields

if TYPE_CHECKING:
    from server.autonomy.terrain_map import TerrainMap

MAP_FILE = "map.npz"
META_FILE = "metadata.json"
SURFACE_FILE = "surface.ply"


def save_map(tmap: TerrainMap, directory: Path) -> Path:
    """Write the map into ``directory`` (created); raises MapBuildError if not writable."""
    import open3d as o3d  # heavy (about 3 s): loaded when a map is first written

    check_writable(directory)
    try:
        np.savez(
            directory / MAP_FILE,
            sdf=tmap.sdf,
            state=tmap.state,
            origin=tmap.origin,
            resolution_m=np.float64(tmap.resolution_m),
            truncation_m=np.float64(tmap.truncation_m),
            surface_points=tmap.surface_points,
            surface_normals=tmap.surface_normals,
        )
        (directory / META_FILE).write_text(metadata_json(tmap.metadata))
        pcd = o3d.t.geometry.PointCloud(
            o3d.core.Tensor.from_numpy(np.ascontiguousarray(tmap.surface_points, np.float32))
        )
        pcd.point.normals = o3d.core.Tensor.from_numpy(
            np.ascontiguousarray(tmap.surface_normals, np.float32)
        )
        if len(tmap.surface_points):
            o3d.t.io.write_point_cloud(directory / SURFACE_FILE, pcd)
    except OSError as exc:
        raise MapBuildError(f"cannot write the map into {directory}: {exc}") from exc
    return directory


def load_map_fields(directory: Path) -> MapFields:
    """Read a map folder written by :func:`save_map`: the TerrainMap's keyword arguments."""
    path = directory / MAP_FILE
    if not path.is_file():
        raise MapBuildError(f"no map at {directory} (missing {MAP_FILE}); build it first")
    try:
        with np.load(path) as z:
            meta_path = directory / META_FILE
            meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
            return MapFields(
                resolution_m=float(z["resolution_m"]),
                origin=z["origin"],
                sdf=z["sdf"],
                state=z["state"],
                truncation_m=float(z["truncation_m"]),
                surface_points=z["surface_points"],
                surface_normals=z["surface_normals"],
                metadata=meta,
            )
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise MapBuildError(f"map file {path} is unreadable ({exc}); rebuild the map") from exc


def check_writable(directory: Path) -> None:
    """Create ``directory`` or raise MapBuildError saying why it cannot be written."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".write_probe"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise MapBuildError(
            f"cannot write the map folder {directory}: {exc.strerror or exc}; "
            "choose another --out folder or fix its permissions"
        ) from exc


def metadata_json(meta: dict[str, Any]) -> str:
    """JSON text of a metadata dict (numpy scalars converted)."""
    return json.dumps(meta, indent=2, default=lambda o: o.item() if hasattr(o, "item") else str(o))
