"""Ray integration: free / occupied / unobserved voxels and the inside rule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.mapping.integrator import build_map_from_rays, inside_mask
from server.autonomy.terrain_map import FREE, OCCUPIED, UNOBSERVED

RES = 0.05


def _plane_rays(z0: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """One scanner at (2, 2, z0 + 1.5) looking at the plane z = z0 over [0, 4]^2."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 4.0, (60000, 2))
    pts = np.column_stack([xy, np.full(len(xy), z0)])
    return np.array([2.0, 2.0, z0 + 1.5]), pts


def test_plane_from_one_scanner_states_and_distance() -> None:
    origin, pts = _plane_rays(0.2)
    m = build_map_from_rays(origin, pts, RES, carve_m=1.0, bounds_xy=(0.0, 0.0, 4.0, 4.0))
    # The returns' voxels are occupied; the beam just above them free.
    i, j = 40, 40
    k_surf = int(np.rint((0.2 - m.origin[2]) / RES))
    assert m.state[i, j, k_surf] == OCCUPIED
    assert m.state[i, j, k_surf + 2] == FREE
    assert m.state[i, j, k_surf - 3] == UNOBSERVED  # below the surface
    # Carving is limited to the last carve_m of each beam: far from the scanner the space
    # 0.9 m above the ground is not reached by any beam's last metre.
    far = np.array([[0.2, 0.2, 0.2 + 0.9]])
    assert not m.observed(far)[0]
    q = np.array([[1.0, 1.5, 0.5], [3.0, 2.5, 0.35], [2.0, 2.0, 0.25]])
    assert np.allclose(m.distance(q), q[:, 2] - 0.2, atol=RES)
    assert m.observed(q).all()
    assert np.all(m.distance(np.array([[1.0, 1.0, 0.1]])) < 0)
    n = m.surface_normals
    assert np.median(n[:, 2]) > 0.99
    assert m.metadata["counts"]["occupied"] == int(np.sum(m.state == OCCUPIED))
    assert 0 < m.metadata["observed_fraction"] < 1


def test_station_index_matches_single_origin() -> None:
    origin, pts = _plane_rays()
    a = build_map_from_rays(origin, pts, RES, bounds_xy=(0.0, 0.0, 4.0, 4.0))
    b = build_map_from_rays(
        origin[None], pts, RES, bounds_xy=(0.0, 0.0, 4.0, 4.0),
        station_index=np.zeros(len(pts), int),
    )
    assert np.array_equal(a.state, b.state) and np.array_equal(a.sdf, b.sdf)


def test_inside_rule_overhang_gap_and_shadow() -> None:
    st = np.zeros((3, 1, 20), np.uint8)
    # Column 0: ground k=2, free 3..4, unobserved gap 5..6, free 7..9 under a plate whose
    # body 10..11 was not seen and whose top 12 was; free above.
    st[0, 0, 2] = OCCUPIED
    st[0, 0, 3:5] = FREE
    st[0, 0, 7:10] = FREE
    st[0, 0, 12] = OCCUPIED
    st[0, 0, 14:18] = FREE
    # Column 1: plain ground at k=4, free above.
    st[1, 0, 4] = OCCUPIED
    st[1, 0, 5:9] = FREE
    # Column 2: no return at all (a shadow), free space seen from k=3 up.
    st[2, 0, 3:10] = FREE
    ins = inside_mask(st, fill_window=3)
    col0 = np.flatnonzero(ins[0, 0])
    # The gap under the plate's free space stays outside, the plate body is solid.
    assert list(col0) == [0, 1, 2, 10, 11, 12]
    assert list(np.flatnonzero(ins[1, 0])) == [0, 1, 2, 3, 4]
    # The shadow takes the lowest neighbouring top (k=4), capped below its own free space.
    assert list(np.flatnonzero(ins[2, 0])) == [0, 1, 2]


def test_bad_rays() -> None:
    with pytest.raises(MapBuildError, match="empty"):
        build_map_from_rays(np.zeros(3), np.zeros((0, 3)))
    with pytest.raises(InvalidInput, match="NaN"):
        build_map_from_rays(np.zeros(3), np.array([[0.0, np.nan, 0.0], [1.0, 1.0, 0.0]]))
    with pytest.raises(InvalidInput, match="station_index"):
        build_map_from_rays(
            np.zeros((2, 3)), np.ones((4, 3)), station_index=np.array([0, 1, 2, 0])
        )
    with pytest.raises(InvalidInput, match="origins"):
        build_map_from_rays(np.zeros((2, 3)), np.ones((4, 3)))
    with pytest.raises(InvalidInput, match="resolution"):
        build_map_from_rays(np.zeros(3), np.ones((4, 3)), resolution_m=-1.0)


def test_resolution_too_fine_for_memory_says_how_much() -> None:
    _, pts = _plane_rays()
    with pytest.raises(MapBuildError, match=r"GB") as err:
        build_map_from_rays(np.array([2.0, 2.0, 1.5]), pts, resolution_m=0.0005)
    assert "coarser resolution" in str(err.value)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    a=st.floats(-0.4, 0.4),
    b=st.floats(-0.4, 0.4),
    c=st.floats(-1.0, 1.0),
    seed=st.integers(0, 2**16),
)
def test_rays_to_random_plane_give_its_distance(a: float, b: float, c: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 3.0, (50000, 2))
    pts = np.column_stack([xy, a * xy[:, 0] + b * xy[:, 1] + c])
    origin = np.array([1.5, 1.5, a * 1.5 + b * 1.5 + c + 1.5])
    m = build_map_from_rays(origin, pts, RES, bounds_xy=(0.0, 0.0, 3.0, 3.0))
    q = np.column_stack([rng.uniform(0.5, 2.5, (3000, 2)), np.zeros(3000)])
    n = np.array([-a, -b, 1.0]) / np.sqrt(1 + a * a + b * b)
    h = rng.uniform(0.0, 0.9, 3000)
    q[:, 2] = a * q[:, 0] + b * q[:, 1] + c
    q += h[:, None] * n
    d = m.distance(q)
    seen = m.observed(q) & (d > 0)
    assert seen.mean() > 0.5
    assert np.max(np.abs(d[seen] - h[seen])) <= RES
    g = m.gradient(q[seen & (h > 0.1) & (h < 0.8)])
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    # The voxel staircase of a tilted plane quantises the gradient a little.
    assert np.median(g @ n) > 0.97 and np.mean(g @ n) > 0.95
