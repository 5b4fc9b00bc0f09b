"""User point clouds (PLY / PCD / XYZ via open3d), with and without scanner origins."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from server.autonomy.errors import MapBuildError
from server.autonomy.mapping.cloud import (
    build_map_from_cloud,
    load_cloud_origins,
    load_point_cloud,
)
from server.autonomy.terrain_map import FREE, OCCUPIED

RES = 0.05


def _terrain_points(seed: int = 0) -> np.ndarray:
    """Ground z = 0.1 x over [0, 3]^2 with a 0.3 m box on it at x, y in [1.2, 1.8]."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 3, (80000, 2))
    z = 0.1 * xy[:, 0]
    box = np.all((xy > 1.2) & (xy < 1.8), axis=1)
    z[box] += 0.3
    return np.column_stack([xy, z])


def _write(path: Path, pts: np.ndarray) -> Path:
    pcd = o3d.t.geometry.PointCloud(o3d.core.Tensor.from_numpy(pts.astype(np.float32)))
    assert o3d.t.io.write_point_cloud(path, pcd)
    return path


@pytest.mark.parametrize("suffix", [".ply", ".pcd", ".xyz"])
def test_cloud_files_round_trip(tmp_path: Path, suffix: str) -> None:
    pts = _terrain_points()
    back, origins = load_point_cloud(_write(tmp_path / f"c{suffix}", pts))
    assert origins is None
    assert back.shape == pts.shape and np.allclose(back, pts, atol=1e-5)


def test_cloud_without_origins_infers_free_space_by_column() -> None:
    pts = _terrain_points()
    m = build_map_from_cloud(pts, resolution_m=RES)
    assert m.metadata["source"] == "cloud_column_free_space"
    q = np.array([[0.5, 0.5, 0.05 + 0.3], [2.5, 2.0, 0.25 + 0.5], [1.5, 1.5, 0.45 + 0.2]])
    assert m.observed(q).all()
    assert np.allclose(m.distance(q), [0.3, 0.5, 0.2], atol=RES)
    i, j = np.rint((np.array([0.5, 0.5]) - m.origin[:2]) / RES).astype(int)
    k = int(np.rint((0.05 - m.origin[2]) / RES))
    assert m.state[i, j, k] == OCCUPIED and m.state[i, j, k + 3] == FREE


def test_cloud_with_one_origin_per_file(tmp_path: Path) -> None:
    pts = _terrain_points()
    origin = load_cloud_origins("1.5,0.2,1.6")
    m = build_map_from_cloud(pts, origin, resolution_m=RES)
    assert m.metadata["source"] == "cloud_with_origins"
    # Just above the ground between the scanner and the box is seen, the ground holds returns.
    rng = np.random.default_rng(3)
    front = np.column_stack([rng.uniform(1.3, 1.7, 400), rng.uniform(0.6, 1.1, 400), np.zeros(400)])
    front[:, 2] = 0.1 * front[:, 0] + 0.06
    assert m.observed(front).mean() > 0.8
    ground = np.rint((front - [0, 0, 0.06] - m.origin) / RES).astype(int)
    assert np.mean(m.state[ground[:, 0], ground[:, 1], ground[:, 2]] == OCCUPIED) > 0.8
    # Beams end at the scanner: nothing beyond it (x far from it, high up) is carved.
    assert not m.observed(np.array([[0.1, 2.9, 1.5]]))[0]
    per_point = load_cloud_origins(str(_write(tmp_path / "o.xyz", np.tile(origin, (len(pts), 1)))))
    m2 = build_map_from_cloud(pts, per_point, resolution_m=RES)
    assert np.count_nonzero(m2.state == FREE) > 0.5 * np.count_nonzero(m.state == FREE)


def test_bad_clouds(tmp_path: Path) -> None:
    with pytest.raises(MapBuildError, match="does not exist"):
        load_point_cloud(tmp_path / "missing.ply")
    (tmp_path / "c.las").write_text("x")
    with pytest.raises(MapBuildError, match="unsupported"):
        load_point_cloud(tmp_path / "c.las")
    (tmp_path / "empty.xyz").write_text("")
    with pytest.raises(MapBuildError, match="empty or unreadable"):
        load_point_cloud(tmp_path / "empty.xyz")
    (tmp_path / "junk.ply").write_bytes(b"this is not a ply file\n\x00\x01")
    with pytest.raises(MapBuildError, match="empty or unreadable|cannot read"):
        load_point_cloud(tmp_path / "junk.ply")
    with pytest.raises(MapBuildError, match="empty"):
        build_map_from_cloud(np.zeros((0, 3)))
    with pytest.raises(MapBuildError, match="GB"):
        build_map_from_cloud(_terrain_points(), resolution_m=0.0004)
