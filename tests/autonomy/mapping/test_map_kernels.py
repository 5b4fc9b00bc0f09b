"""The compiled map build (server/autonomy/mapping/map_kernels.py) against the numpy build it
replaced (legacy_map_build.py): the same voxel states and signed distances, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.mapping.esdf import signed_distance
from server.autonomy.mapping.grid import GridSpec
from server.autonomy.mapping.integrator import IntegratorParams, carve_free, inside_mask
from server.autonomy.terrain_map import FREE, OCCUPIED, UNOBSERVED
from tests.autonomy.mapping import legacy_map_build as legacy


def _rays(seed: int, n: int, outside: float) -> tuple[GridSpec, np.ndarray, np.ndarray]:
    """A 3 x 3 x 2 m grid and rays from a few origins, some ending or starting outside it."""
    rng = np.random.default_rng(seed)
    grid = GridSpec((0.0, 0.0, 0.0), (60, 61, 40), 0.05)
    hits = rng.uniform(-outside, 3.0 + outside, (n, 3)) * [1.0, 1.0, 0.66]
    origins = rng.uniform(-1.0, 4.0, (n, 3)) + [0.0, 0.0, 1.0]
    return grid, origins, hits


@pytest.mark.parametrize("outside", [0.0, 0.7])
@pytest.mark.parametrize("step", [1.0, 0.7])
def test_carving_marks_the_voxels_the_numpy_carving_marked(outside: float, step: float) -> None:
    grid, origins, hits = _rays(3, 150_000, outside)
    params = IntegratorParams(carve_step_voxels=step, threads=2)
    new = np.zeros(grid.voxels, np.uint8)
    old = np.zeros(grid.voxels, np.uint8)
    carve_free(new, grid, origins, hits, params)
    legacy.carve_free(old, grid, origins, hits, params)
    assert (old == FREE).sum() > 10_000
    np.testing.assert_array_equal(new, old)
    # one scanner position, as a station's rays arrive
    new[:] = 0
    old[:] = 0
    carve_free(new, grid, origins[0], hits, params)
    legacy.carve_free(old, grid, np.broadcast_to(origins[0], hits.shape), hits, params)
    np.testing.assert_array_equal(new, old)


def _state(seed: int, shape: tuple[int, int, int]) -> np.ndarray:
    """A terrain-like state grid: occupied surface with holes, free above it, an overhang,
    unobserved columns and unobserved voxels under and above the surface."""
    rng = np.random.default_rng(seed)
    nx, ny, nz = shape
    x, y = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    top = (nz // 2 + 4 * np.sin(x / 6.0) * np.cos(y / 9.0)).astype(int)
    k = np.arange(nz)[None, None, :]
    state = np.zeros(shape, np.uint8)
    state[(k > top[..., None]) & (k <= top[..., None] + 8)] = FREE
    state[k == top[..., None]] = OCCUPIED
    state[nx // 3, :, nz // 2 + 7] = OCCUPIED  # an overhang over free space
    state[rng.random(shape) < 0.05] = UNOBSERVED
    n = min(12, nx * ny // 8)
    state[rng.integers(0, nx, n), rng.integers(0, ny, n), :] = UNOBSERVED  # scan shadows
    return state


@given(seed=st.integers(0, 2**31 - 1), nx=st.integers(2, 140), ny=st.integers(2, 90))
@settings(max_examples=15, deadline=None)
def test_inside_mask_is_the_numpy_mask(seed: int, nx: int, ny: int) -> None:
    state = _state(seed, (nx, ny, 30))
    for threads in (1, 2):
        np.testing.assert_array_equal(inside_mask(state, 9, threads), legacy.inside_mask(state, 9))


@pytest.mark.parametrize("offset", [0.0, 0.5])
@pytest.mark.parametrize("tile", [400, 37])
def test_signed_distance_is_the_two_edt_distance(offset: float, tile: int) -> None:
    inside = legacy.inside_mask(_state(5, (130, 90, 48)), 9)
    inside[:, :, :3] = True
    inside[100:, 60:, :] = False  # a tile without terrain (all outside) when tiles are small
    new = signed_distance(inside, 0.05, 0.5, tile_voxels=tile, zero_offset_voxels=offset)
    old = legacy.signed_distance(inside, 0.05, 0.5, tile_voxels=tile, zero_offset_voxels=offset)
    assert np.count_nonzero(np.abs(old) < 0.5) > 100_000
    np.testing.assert_array_equal(new, old)


@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5000), span=st.integers(1, 10**9))
@settings(max_examples=30, deadline=None)
def test_voxel_sums_are_numpys_unique_and_bincount(seed: int, n: int, span: int) -> None:
    from server.autonomy.mapping.map_kernels import voxel_sums

    rng = np.random.default_rng(seed)
    lin = rng.integers(0, span, n).astype(np.int64 if seed % 2 else np.int32)
    hits = rng.normal(0.0, 30.0, (n, 3))
    u, first, count, sums = voxel_sums(lin, hits, np.argsort(lin, kind="stable"))
    ru, rfirst, rinv, rcount = np.unique(lin, return_index=True, return_inverse=True, return_counts=True)
    rsums = np.stack([np.bincount(rinv, hits[:, a], len(ru)) for a in range(3)], axis=1)
    np.testing.assert_array_equal(u, ru)
    np.testing.assert_array_equal(first, rfirst)
    np.testing.assert_array_equal(count, rcount)
    np.testing.assert_array_equal(sums, rsums)  # the same additions in the same order


@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 3000))
@settings(max_examples=20, deadline=None)
def test_voxel_ids_are_the_grids_linear_index(seed: int, n: int) -> None:
    from server.autonomy.mapping.integrator import _linear_index
    from server.autonomy.mapping.map_kernels import voxel_ids

    rng = np.random.default_rng(seed)
    grid = GridSpec((0.3, -1.2, 4.05), (37, 52, 29), 0.05)
    pts = rng.uniform(-0.5, 3.2, (n, 3)) + [0.0, -1.2, 4.0]
    pts[: n // 3] = np.round(pts[: n // 3] / 0.025) * 0.025  # on voxel faces: ties at +0.5
    lin, ok = voxel_ids(pts, np.asarray(grid.origin), grid.resolution_m, np.asarray(grid.shape))
    ref_lin, ref_ok = _linear_index(grid, grid.index_of(pts))
    assert n < 300 or 0 < ok.sum() < n  # points inside and outside the grid
    np.testing.assert_array_equal(ok, ref_ok)
    np.testing.assert_array_equal(lin, ref_lin)
