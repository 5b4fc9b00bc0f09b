"""Tests of server/sim/sites: heightfield meshes, slabs, the three site types, mesh files."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.sim.raycast import MeshRaycaster
from server.sim.sites import generate_site, heightfield_mesh, load_site_mesh, save_site_mesh
from server.sim.sites.fields import SiteGrid
from server.sim.sites.missions import MAP_MARGIN_M, drivability
from server.sim.sites.profiles import SITE_PROFILES
from server.sim.sites.slabs import Slab, convex_polygon, slab_mesh
from server.sim.sites.stats import mesh_sha256


@settings(max_examples=40, deadline=None)
@given(
    nx=st.integers(2, 25),
    ny=st.integers(2, 25),
    res=st.floats(0.01, 1.0),
    ox=st.floats(-50, 50),
    oy=st.floats(-50, 50),
    seed=st.integers(0, 2**16),
)
def test_heightfield_mesh_counts_winding_and_manifold(nx, ny, res, ox, oy, seed):
    h = np.random.default_rng(seed).normal(0, 1.0, (nx, ny))
    v, t = heightfield_mesh(h, res, (ox, oy))
    assert v.shape == (nx * ny, 3) and v.dtype == np.float64
    assert t.shape == (2 * (nx - 1) * (ny - 1), 3) and t.dtype == np.int32
    assert t.min() == 0 and t.max() == nx * ny - 1
    np.testing.assert_allclose(v[:, 2], h.ravel())
    np.testing.assert_allclose(v[ny + 1, :2], [ox + res, oy + res])
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    cross_z = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    np.testing.assert_allclose(cross_z, res * res, rtol=1e-6)  # CCW from above, non-degenerate
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert counts.max() <= 2  # every edge in at most two triangles
    boundary = np.sum(counts == 1)
    assert boundary == 2 * (nx - 1) + 2 * (ny - 1)


@pytest.mark.parametrize(
    "heights, res",
    [(np.zeros(5), 0.05), (np.zeros((1, 4)), 0.05), (np.full((3, 3), np.nan), 0.05), (np.zeros((3, 3)), 0.0),
     (np.zeros((3, 3)), float("nan")), (np.zeros((2, 2, 2)), 0.1)],
)
def test_heightfield_mesh_rejects_bad_input(heights, res):
    with pytest.raises(InvalidInput):
        heightfield_mesh(heights, res)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    n=st.integers(3, 12),
    z0=st.floats(-1, 1),
    thick=st.floats(0.01, 0.5),
)
def test_slab_mesh_is_watertight_with_outward_normals(seed, n, z0, thick):
    pts = np.random.default_rng(seed).uniform(-1, 1, (n, 2))
    try:
        poly = convex_polygon(pts)
    except Exception:  # collinear random points: no hull
        return
    slab = Slab(poly, z0, z0 + thick)
    v, t = slab_mesh(slab)
    mesh = trimesh.Trimesh(v, t, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    area = trimesh.Trimesh(np.column_stack([poly, np.zeros(len(poly))]), [[0, i, i + 1] for i in range(1, len(poly) - 1)]).area
    assert mesh.volume == pytest.approx(area * thick, rel=1e-6)  # positive: normals outward


def test_slab_rejects_bad_shapes():
    with pytest.raises(InvalidInput):
        slab_mesh(Slab(np.array([[0, 0], [1, 0], [0, 1.0]]), 0.3, 0.2))
    with pytest.raises(InvalidInput):
        convex_polygon(np.zeros((2, 2)))


@pytest.fixture(scope="module")
def sites():
    return {1: generate_site(1, 0, 16.0), 2: generate_site(2, 0, 16.0), 3: generate_site(3, 0, 20.0)}


def test_site1_is_benign(sites):
    st1 = sites[1].stats
    assert st1["max_feature_height_m"] <= 0.16
    assert 0.0 < st1["nodule_height_m"]["max"] <= 0.15
    assert st1["crust_rim_max_m"] <= 0.04
    assert 0.01 <= st1["nodule_density_per_m2"] <= 0.1
    assert st1["overhang_count"] == 0 and st1["n_slabs"] == 0
    assert st1["roughness_m"] < 0.03
    assert st1["drivable_fraction"] > 0.7


def test_site2_is_rough_with_nodules_pinnacles_and_rims(sites):
    st2 = sites[2].stats
    assert st2["n_nodules"] > 50 and st2["n_pinnacles"] > 10
    assert st2["nodule_density_per_m2"] >= 0.3
    for key in ("nodule_height_m", "pinnacle_height_m"):
        assert st2[key]["min"] >= 0.195 and st2[key]["max"] <= 0.6
    assert st2["pinnacle_height_m"]["mean"] > st2["nodule_height_m"]["mean"]
    assert 0.06 <= st2["crust_rim_max_m"] <= 0.2 and st2["n_plates"] > 30
    assert st2["roughness_m"] > 3 * sites[1].stats["roughness_m"]
    assert 0.3 <= st2["max_feature_height_m"] <= 0.6


def test_site3_has_ridges_and_measured_overhangs(sites):
    st3 = sites[3].stats
    assert st3["n_ridges"] >= 3
    assert st3["ridge_height_m"]["min"] >= 0.3 and st3["ridge_height_m"]["max"] <= 0.8
    assert st3["overhang_count"] > 0 and st3["overhang_count"] <= st3["n_slabs"]
    assert st3["overhang_area_m2"] > 0.1
    r = DEFAULT_SPEC.wheel_radius_m
    assert r < st3["overhang_clearance_m"]["min"] and st3["overhang_clearance_m"]["mean"] < 2 * r


def test_site3_overhangs_are_3d_geometry_seen_from_above_and_side(sites):
    site = sites[3]
    caster = MeshRaycaster(site.vertices, site.triangles)
    hf = site.heightfield_m
    res = site.resolution_m
    for slab in site.stats["slabs"][:4]:
        poly = np.array(slab["polygon_xy_m"])
        zb, zt = slab["z_bottom_m"], slab["z_top_m"]
        # The outer rim point of the plate (farthest from the ridge it is embedded in).
        c = poly.mean(axis=0)
        i, j = np.rint(poly / res).astype(int).T
        outer = poly[np.argmin(hf[i, j])]
        p = c + 0.85 * (outer - c)
        ground = hf[tuple(np.rint(p / res).astype(int))]
        if ground > zb - 0.05:
            continue
        down, _ = caster.cast([[p[0], p[1], 5.0]], [[0, 0, -1]])
        assert 5.0 - down[0] == pytest.approx(zt, abs=1e-4)  # seen from above: the plate top
        below, _ = caster.cast([[p[0], p[1], zb - 0.01]], [[0, 0, -1]])
        assert np.isfinite(below[0])  # the ground under the plate exists
        up, _ = caster.cast([[p[0], p[1], ground + 0.005]], [[0, 0, 1]])
        assert ground + 0.005 + up[0] == pytest.approx(zb, abs=1e-4)  # air gap under it
        side_origin = np.array([p[0], p[1], 0.5 * (zb + zt)]) + 3.0 * np.append(outer - c, 0) / np.linalg.norm(outer - c)
        side, _ = caster.cast([side_origin], [np.array([p[0], p[1], 0.5 * (zb + zt)]) - side_origin])
        assert side[0] < 3.0  # seen from the side: the plate edge
        return
    pytest.fail("no plate with a clear gap under its outer part")


def _check_mission(site, max_relief):
    m = site.mission
    assert m is not None and 2 <= len(m.goals) <= 4
    pts = np.array([m.start[:2], *m.goals])
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    interior = site.size_m - 2 * MAP_MARGIN_M
    assert np.all(legs >= min(10.0, 0.45 * interior) - 1e-9) and np.all(legs <= 25.0)
    assert np.all(pts >= MAP_MARGIN_M) and np.all(pts <= site.size_m - MAP_MARGIN_M)
    first = pts[1] - pts[0]
    assert m.start[2] == pytest.approx(np.arctan2(first[1], first[0]), abs=1e-3)
    grid = SiteGrid(site.size_m, site.resolution_m)
    drv = drivability(grid, site.heightfield_m, np.zeros(grid.shape, bool))
    assert np.all(drv.relief_at(pts) <= max_relief + 1e-9)
    for slab in site.stats.get("slabs", []):
        d = np.linalg.norm(pts[:, None, :] - np.array(slab["polygon_xy_m"])[None], axis=2)
        assert d.min() > 1.0


@pytest.mark.parametrize("site_id", [1, 2, 3])
def test_mission_and_fragile_patches_on_drivable_ground(sites, site_id):
    site = sites[site_id]
    thr = SITE_PROFILES[site_id].drivable_relief_m
    _check_mission(site, thr)
    assert len(site.fragile) >= 1 and site.stats["n_fragile"] == len(site.fragile)
    wheel_load = DEFAULT_SPEC.total_mass_kg * 9.81 / 4
    grid = SiteGrid(site.size_m, site.resolution_m)
    drv = drivability(grid, site.heightfield_m, np.zeros(grid.shape, bool))
    for f in site.fragile:
        assert MAP_MARGIN_M <= f.x <= site.size_m - MAP_MARGIN_M
        assert 0.3 <= f.radius_m <= 0.7 and 0.08 <= f.depth_m <= 0.2
        assert 0.69 * wheel_load <= f.break_load_n <= 1.31 * wheel_load
        assert drv.relief_at(np.array([[f.x, f.y]]))[0] <= thr + 1e-9


def test_same_seed_same_site_other_seed_differs(sites):
    again = generate_site(3, 0, 20.0)
    assert again.stats["mesh_sha256"] == sites[3].stats["mesh_sha256"]
    assert mesh_sha256(again.vertices, again.triangles) == sites[3].stats["mesh_sha256"]
    assert again.mission == sites[3].mission and again.fragile == sites[3].fragile
    other = generate_site(3, 1, 20.0)
    assert other.stats["mesh_sha256"] != sites[3].stats["mesh_sha256"]
    assert other.mission != sites[3].mission


def test_default_40m_site_is_deterministic_and_sized():
    a = generate_site(2, seed=7)
    b = generate_site(2, seed=7)
    assert a.stats["mesh_sha256"] == b.stats["mesh_sha256"]
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert a.vertices.shape == (801 * 801, 3) and a.triangles.shape == (2 * 800 * 800, 3)
    assert a.vertices[:, :2].min() == 0.0 and a.vertices[:, :2].max() == pytest.approx(40.0)
    assert 0.6 <= a.stats["nodule_density_per_m2"] <= 0.8
    hist = a.stats["height_histogram"]
    assert sum(hist["counts"]) == 801 * 801 and len(hist["bin_edges_m"]) == len(hist["counts"]) + 1


def test_small_site_and_coarse_resolution_work():
    s = generate_site(3, seed=2, size_m=5.0, resolution_m=0.1)
    assert s.vertices.shape[0] >= 51 * 51
    assert s.mission is None  # too small for 2 legs inside a 2 m margin


@pytest.mark.parametrize(
    "kwargs",
    [dict(site_id=0), dict(site_id=4), dict(site_id="1"), dict(site_id=True), dict(site_id=1, size_m=4.9),
     dict(site_id=1, size_m=100.5), dict(site_id=1, size_m=float("nan")), dict(site_id=1, resolution_m=0.0),
     dict(site_id=1, seed=-1)],
)
def test_generate_site_rejects_bad_arguments(kwargs):
    with pytest.raises(InvalidInput) as err:
        generate_site(**kwargs)
    assert "use" in str(err.value)


def test_mesh_round_trip_and_file_errors(tmp_path, sites):
    site = sites[3]
    path = save_site_mesh(site, tmp_path / "s3.ply")
    v, t = load_site_mesh(path)
    np.testing.assert_array_equal(v, site.vertices)
    np.testing.assert_array_equal(t, site.triangles)
    with pytest.raises(InvalidInput, match="does not exist"):
        save_site_mesh(site, tmp_path / "missing" / "s.ply")
    with pytest.raises(InvalidInput, match="folder"):
        save_site_mesh(site, tmp_path)
    with pytest.raises(InvalidInput, match="does not exist"):
        load_site_mesh(tmp_path / "nope.ply")
    (tmp_path / "bad.ply").write_text("not a mesh")
    with pytest.raises(InvalidInput):
        load_site_mesh(tmp_path / "bad.ply")


@settings(max_examples=12, deadline=None)
@given(site_id=st.integers(1, 3), seed=st.integers(0, 10_000), size=st.floats(5.0, 15.0))
def test_any_small_site_is_a_valid_mesh_with_a_valid_mission(site_id, seed, size):
    s = generate_site(site_id, seed=seed, size_m=size, resolution_m=0.1)
    n = int(round(size / 0.1)) + 1
    assert s.heightfield_m.shape == (n, n)
    assert np.all(np.isfinite(s.vertices))
    assert s.vertices[:, :2].min() >= 0.0 and s.vertices[:, :2].max() <= n * 0.1
    assert s.triangles.min() >= 0 and s.triangles.max() < len(s.vertices)
    assert s.stats["overhang_count"] <= s.stats["n_slabs"]
    if s.mission is not None:
        pts = np.array([s.mission.start[:2], *s.mission.goals])
        assert 2 <= len(s.mission.goals) <= 4
        assert np.all(pts >= MAP_MARGIN_M - 1e-9) and np.all(pts <= size - MAP_MARGIN_M + 1e-9)
    else:
        assert size < 12.0  # only sites too small for two legs inside the margin lack one
