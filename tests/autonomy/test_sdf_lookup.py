"""SdfLookup: the max-filtered "occupied near" lookup equals the explicit voxel-block check."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.sdf_lookup import OCCUPIED_STATE, SdfLookup
from server.autonomy.terrain_map import OCCUPIED, UNOBSERVED, TerrainMap


def _sparse_map(seed: int) -> TerrainMap:
    """A 2 m plane whose state holds scattered OCCUPIED voxels over UNOBSERVED (a LiDAR-like map)."""
    m = TerrainMap.from_heightfield(np.zeros((41, 41)), 0.05)
    rng = np.random.default_rng(seed)
    state = np.full(m.state.shape, UNOBSERVED, dtype=np.uint8)
    state[rng.random(state.shape) < 0.002] = OCCUPIED
    m.state = state
    return m


def _block_check(lk: SdfLookup, pts: np.ndarray, r: int) -> np.ndarray:
    k = np.arange(-r, r + 1)
    offs = np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1).reshape(-1, 3)
    block = pts[:, None, :] + offs[None] * lk.resolution_m
    return (lk.state(block) == OCCUPIED_STATE).any(axis=1)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 50), radius=st.sampled_from([1, 2, 3]))
def test_occupied_near_matches_the_explicit_block(seed: int, radius: int) -> None:
    m = _sparse_map(seed)
    lk = SdfLookup(m, top_filter_radius_m=0.1)
    rng = np.random.default_rng(seed + 100)
    lo, hi = lk.bounds_min - 0.2, lk.bounds_max + 0.2  # includes points near and past the edges
    few = rng.uniform(lo, hi, size=(3, 3))  # too few to pay for the filter: block lookups
    np.testing.assert_array_equal(lk.occupied_near(few, radius_vox=radius), _block_check(lk, few, radius))
    assert radius not in lk._occ_near
    pts = rng.uniform(lo, hi, size=(3000, 3))  # enough: the max-filtered grid is built
    got = lk.occupied_near(pts, radius_vox=radius)
    assert radius in lk._occ_near
    want = _block_check(lk, pts, radius)
    assert got.shape == (3000,)
    assert got.any() and not got.all()
    np.testing.assert_array_equal(got, want)


def test_occupied_near_keeps_the_input_shape() -> None:
    lk = SdfLookup(_sparse_map(1), top_filter_radius_m=0.1)
    pts = np.zeros((5, 4, 3)) + 1.0
    assert lk.occupied_near(pts).shape == (5, 4)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), p_free=st.floats(0.05, 0.6))
def test_undercut_columns_equal_the_free_below_occupied_definition(seed: int, p_free: float) -> None:
    """undercut_xy (two argmax passes) equals "a FREE voxel with an OCCUPIED one at or above
    it", grown by the sphere radius plus a voxel, computed by a cumulative sum."""
    from scipy.ndimage import maximum_filter

    from server.autonomy.sdf_lookup import FREE_STATE

    m = TerrainMap.from_heightfield(np.zeros((31, 31)), 0.05)
    rng = np.random.default_rng(seed)
    u = rng.random(m.state.shape)
    state = np.full(m.state.shape, UNOBSERVED, dtype=np.uint8)
    state[u < p_free] = FREE_STATE
    state[u > 0.97] = OCCUPIED
    m.state = state
    lk = SdfLookup(m, top_filter_radius_m=0.1)
    occ = state == OCCUPIED_STATE
    above = np.cumsum(occ[:, :, ::-1], axis=2)[:, :, ::-1] > 0
    undercut = ((state == FREE_STATE) & above).any(axis=2)
    k = int(np.ceil(0.1 / 0.05))
    expected = maximum_filter(undercut, size=2 * (k + 1) + 1, mode="nearest")
    assert np.array_equal(lk.undercut_xy, expected)
    assert undercut.any()  # the case is not vacuous
