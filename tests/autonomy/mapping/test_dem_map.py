"""The DEM's triangle mesh, and the mesh of only its observed part."""

from __future__ import annotations

import numpy as np

from server.autonomy.mapping.dem_map import dem_mesh, observed_dem_mesh


def test_observed_dem_mesh_drops_unobserved_nodes_and_their_triangles() -> None:
    h = np.arange(12.0).reshape(3, 4)
    v, t = dem_mesh(h, 0.5, (1.0, 2.0))
    assert v.shape == (12, 3) and t.shape == (2 * 2 * 3, 3)
    assert v[5].tolist() == [1.5, 2.5, 5.0]  # node (1, 1)
    h[2, 3] = np.nan  # a corner node unobserved: both triangles of its cell go, and it
    ov, ot = observed_dem_mesh(h, 0.5, (1.0, 2.0))
    assert len(ot) == len(t) - 2 and len(ov) == 11
    assert np.isfinite(ov).all() and ot.max() == len(ov) - 1
    # every kept triangle is a triangle of the full mesh, renumbered
    full = {tuple(sorted(map(tuple, v[tri]))) for tri in t}
    assert all(tuple(sorted(map(tuple, ov[tri]))) in full for tri in ot)
