"""Site maps: ESDF accuracy against the true mesh, the cache, bad inputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from scipy.spatial import cKDTree

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.terrain_map import TerrainMap
from server.sim.raycast import MeshRaycaster
from server.sim.site_map import build_site_map, load_or_build_site_map
from server.sim.sites import generate_site
from server.sim.survey import ground_height

RES = 0.05


@pytest.fixture(scope="module")
def ridge_build():  # type: ignore[no-untyped-def]
    site = generate_site(3, seed=1, size_m=12.0)
    return site, build_site_map(site, resolution_m=RES, spacing_m=6.0)


def test_esdf_matches_true_mesh_distance_within_a_voxel(ridge_build) -> None:  # type: ignore[no-untyped-def]
    site, build = ridge_build
    m = build.tmap
    rng = np.random.default_rng(0)
    p = rng.uniform([0.5, 0.5, m.bounds_min[2]], [11.5, 11.5, m.bounds_max[2]], (300000, 3))
    d = m.distance(p)
    keep = m.observed(p) & (d > 0)
    p, d = p[keep], d[keep]
    true_d = MeshRaycaster(site.vertices, site.triangles).distance(p)
    near = true_d < 1.0
    p, d, true_d = p[near], d[near], true_d[near]
    assert len(p) > 20000
    err = np.abs(d - true_d)
    # Where the nearest true surface point was itself scanned (a return within 1.5 voxels),
    # the ESDF is within one voxel of the true distance (all but ~1e-4 of the points: a
    # grazing beam can mark a voxel that holds the surface free; those stay within 1.5).
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor.from_numpy(site.vertices.astype(np.float32)),
        o3d.core.Tensor.from_numpy(site.triangles.astype(np.uint32)),
    )
    closest = scene.compute_closest_points(o3d.core.Tensor.from_numpy(p.astype(np.float32)))
    gap, _ = cKDTree(m.surface_points).query(closest["points"].numpy())
    seen = gap < 1.5 * RES
    assert seen.mean() > 0.95
    assert np.mean(err[seen] <= RES) > 0.999
    assert err[seen].max() <= 2.0 * RES
    # Over all observed free points (shadows included) nearly all are within a voxel.
    assert np.mean(err <= RES) > 0.99
    assert np.mean(err) < 0.3 * RES


def test_map_states_and_overhangs(ridge_build) -> None:  # type: ignore[no-untyped-def]
    site, build = ridge_build
    m = build.tmap
    c = m.counts()
    assert c["free"] > 0 and c["occupied"] > 0 and c["unobserved"] > 0
    assert m.sdf.dtype == np.float32 and np.abs(m.sdf).max() <= m.truncation_m + 1e-6
    assert m.truncation_m >= 1.0
    # Away from the edges, just above the ground is observed almost everywhere; higher up
    # the ridges' shadows (and carving only the last 2 m of each beam) leave more unseen.
    rc = MeshRaycaster(site.vertices, site.triangles)
    xy = np.random.default_rng(5).uniform(1.0, 11.0, (4000, 2))
    z = ground_height(rc, xy, 5.0)
    for h, frac in ((0.1, 0.9), (0.2, 0.9), (0.4, 0.75)):
        assert np.mean(m.observed(np.column_stack([xy, z + h]))) > frac
    n = m.surface_normals
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0) and np.median(n[:, 2]) > 0.9
    e = m.elevation()
    assert np.isfinite(e.heights).mean() > 0.8


def test_cache_round_trip_and_mesh(tmp_path: Path) -> None:
    a = load_or_build_site_map(1, seed=2, size_m=6.0, cache_root=tmp_path)
    folder = Path(a.metadata["cache_dir"])
    assert folder.name == "site1_seed2_6m_5cm" and a.metadata["from_cache"] is False
    assert (folder / "terrain_mesh.ply").is_file() and (folder / "map.npz").is_file()
    b = load_or_build_site_map(1, seed=2, size_m=6.0, cache_root=tmp_path)
    assert b.metadata["from_cache"] is True
    assert np.array_equal(a.sdf, b.sdf) and np.array_equal(a.state, b.state)
    assert isinstance(TerrainMap.load(folder), TerrainMap)


def test_bad_site_arguments(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="site id"):
        load_or_build_site_map(4, cache_root=tmp_path)
    with pytest.raises(InvalidInput, match="size"):
        load_or_build_site_map(1, size_m=150.0, cache_root=tmp_path)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(MapBuildError, match="cannot write"):
        load_or_build_site_map(1, size_m=5.0, cache_root=blocker / "cache")
    with pytest.raises(MapBuildError, match="GB"):
        build_site_map(generate_site(1, seed=0, size_m=5.0), resolution_m=0.001)
