"""TerrainMap: queries, DEM maps, files (geometry checked against analytic planes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.terrain_map import FREE, OCCUPIED, UNOBSERVED, TerrainMap

RES = 0.05


def _plane_map(a: float, b: float, c: float, n: int = 48) -> TerrainMap:
    xs = np.arange(n) * RES
    x, y = np.meshgrid(xs, xs, indexing="ij")
    return TerrainMap.from_heightfield(a * x + b * y + c, RES)


def _plane_distance(p: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    return (p[:, 2] - (a * p[:, 0] + b * p[:, 1] + c)) / np.sqrt(1 + a * a + b * b)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    a=st.floats(-0.6, 0.6),
    b=st.floats(-0.6, 0.6),
    c=st.floats(-2.0, 2.0),
    seed=st.integers(0, 2**16),
)
def test_plane_distance_matches_analytic(a: float, b: float, c: float, seed: int) -> None:
    m = _plane_map(a, b, c)
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.8, 1.55, (2000, 2))
    true_d = rng.uniform(-0.9, 0.9, 2000)
    n = np.array([-a, -b, 1.0]) / np.sqrt(1 + a * a + b * b)
    base = np.column_stack([xy, a * xy[:, 0] + b * xy[:, 1] + c])
    p = base + true_d[:, None] * n
    assert np.allclose(_plane_distance(p, a, b, c), true_d)
    d = m.distance(p)
    # Far from the edges: within a voxel everywhere, exact in the near band.
    interior = np.all((p[:, :2] > 0.9) & (p[:, :2] < 1.45), axis=1) | (np.abs(true_d) < 0.1)
    assert np.max(np.abs(d - true_d)[interior]) <= RES
    near = np.abs(true_d) < 0.1
    assert np.max(np.abs(d - true_d)[near]) < 2e-3
    g = m.gradient(p[near])
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    assert np.min(g @ n) > 0.99


def test_gradient_points_up_on_flat_ground_and_outside_is_free() -> None:
    m = _plane_map(0.0, 0.0, 0.3)
    p = np.array([[1.0, 1.0, 0.4], [1.2, 0.7, 0.6], [0.5, 1.5, 0.31]])
    g = m.gradient(p)
    assert np.allclose(g / np.linalg.norm(g, axis=1, keepdims=True), [0, 0, 1], atol=1e-3)
    assert np.allclose(m.distance(p), p[:, 2] - 0.3, atol=1e-3)
    far = np.array([[50.0, 0.0, 0.0], [1.0, 1.0, -30.0]])
    assert np.all(m.distance(far) == m.truncation_m)
    assert not m.observed(far).any()
    assert np.all(m.gradient(far) == 0)
    assert not m.contains(far).any() and m.contains(p).all()
    assert m.observed(p).all()


def test_sdf_is_clipped_and_states_split_at_surface() -> None:
    m = _plane_map(0.1, 0.0, 0.0)
    assert m.sdf.dtype == np.float32 and m.state.dtype == np.uint8
    assert np.abs(m.sdf).max() <= m.truncation_m + 1e-6
    assert set(np.unique(m.state)) == {FREE, OCCUPIED}
    assert np.all(m.state[m.sdf < 0] == OCCUPIED) and np.all(m.state[m.sdf > 0] == FREE)
    c = m.counts()
    assert c["unobserved"] == 0 and c["free"] + c["occupied"] == m.sdf.size


def test_elevation_and_surface_normals() -> None:
    m = _plane_map(0.3, -0.2, 0.5)
    e = m.elevation()
    xs = e.x0 + e.resolution_m * np.arange(e.heights.shape[0])
    ys = e.y0 + e.resolution_m * np.arange(e.heights.shape[1])
    x, y = np.meshgrid(xs, ys, indexing="ij")
    assert np.allclose(e.heights, 0.3 * x - 0.2 * y + 0.5, atol=2e-3)
    coarse = m.elevation(0.2)
    assert coarse.resolution_m == 0.2 and coarse.heights.shape == (12, 12)
    q = np.array([[1.0, 1.0, 0.3 - 0.2 + 0.5], [0.6, 1.2, 0.6]])
    nrm = m.surface_normals_at_scale(q, 0.2)
    expect = np.array([-0.3, 0.2, 1.0]) / np.linalg.norm([-0.3, 0.2, 1.0])
    assert np.allclose(nrm, expect, atol=1e-3)


def test_save_load_round_trip(tmp_path: Path) -> None:
    m = _plane_map(0.2, 0.1, -0.4, n=30)
    m.state[0, 0, :] = UNOBSERVED
    m.metadata["site_id"] = 2
    out = m.save(tmp_path / "m")
    assert (out / "map.npz").is_file() and (out / "surface.ply").is_file()
    back = TerrainMap.load(out)
    assert np.array_equal(back.sdf, m.sdf) and np.array_equal(back.state, m.state)
    assert np.allclose(back.origin, m.origin) and back.resolution_m == m.resolution_m
    assert np.allclose(back.surface_points, m.surface_points)
    assert back.metadata["site_id"] == 2
    p = np.random.default_rng(1).uniform(back.bounds_min, back.bounds_max, (500, 3))
    assert np.array_equal(back.distance(p), m.distance(p))


def test_bad_inputs(tmp_path: Path) -> None:
    m = _plane_map(0.0, 0.0, 0.0, n=10)
    with pytest.raises(InvalidInput, match="shape"):
        m.distance(np.zeros((4, 2)))
    with pytest.raises(InvalidInput, match="NaN"):
        m.gradient(np.array([[np.nan, 0.0, 0.0]]))
    with pytest.raises(InvalidInput, match="NaN"):
        TerrainMap.from_heightfield(np.full((5, 5), np.nan), RES)
    with pytest.raises(InvalidInput, match="2-D"):
        TerrainMap.from_heightfield(np.zeros(5), RES)
    with pytest.raises(MapBuildError, match="build it first"):
        TerrainMap.load(tmp_path / "nothing")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(MapBuildError, match="cannot write"):
        m.save(blocker / "sub")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "map.npz").write_text("garbage")
    with pytest.raises(MapBuildError, match="unreadable"):
        TerrainMap.load(tmp_path / "bad")
    with pytest.raises(InvalidInput, match="differ"):
        TerrainMap(RES, np.zeros(3), np.zeros((3, 3, 3)), np.zeros((3, 3, 2)), 1.0)
