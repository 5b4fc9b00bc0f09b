"""Tiled near-surface signed distance against analytic shapes."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.mapping.esdf import signed_distance


@pytest.mark.parametrize("tile", [7, 400])
def test_sphere_sdf_within_one_voxel_and_tiling_exact(tile: int) -> None:
    res = 0.05
    n = 60
    c = np.array([1.5, 1.4, 1.45])
    g = np.indices((n, n, n)).reshape(3, -1).T * res
    r = np.linalg.norm(g - c, axis=1).reshape(n, n, n)
    inside = r < 0.6
    sdf = signed_distance(inside, res, truncation_m=0.5, tile_voxels=tile)
    true_d = r - 0.6
    band = np.abs(true_d) < 0.45
    assert np.max(np.abs(sdf[band] - true_d[band])) <= res
    assert np.all(np.abs(sdf) <= 0.5 + 1e-6)
    assert np.all((sdf < 0) == inside)
    if tile != 400:
        whole = signed_distance(inside, res, truncation_m=0.5, tile_voxels=400)
        assert np.array_equal(sdf, whole)


def test_uniform_columns_and_bad_input() -> None:
    inside = np.zeros((5, 5, 8), bool)
    assert np.all(signed_distance(inside, 0.1, 1.0) == np.float32(1.0))
    with pytest.raises(InvalidInput):
        signed_distance(np.zeros((3, 3)), 0.1, 1.0)
