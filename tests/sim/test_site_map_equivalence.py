"""The site map built by the compiled build equals the one the numpy build made (session 10).

The numpy carving, inside mask and two-EDT signed distance (tests/autonomy/mapping/
legacy_map_build.py) are patched into the integrator for the reference build; everything else
(survey, returns, surface points) is the same code. Exact equality: the kernels repeat the
numpy arithmetic in the same precision.
"""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.mapping import integrator
from server.sim.site_map import build_site_map
from server.sim.sites import generate_site
from tests.autonomy.mapping import legacy_map_build as legacy


def _legacy_carve(flat, grid, origins, hits, params) -> None:  # type: ignore[no-untyped-def]
    """The numpy carving took one origin per ray (the integrator broadcast the station's)."""
    legacy.carve_free(flat, grid, np.broadcast_to(origins.reshape(-1, 3), hits.shape), hits, params)


@pytest.mark.parametrize("site_id", [2, 3])
def test_site_map_equals_the_numpy_build(site_id: int, monkeypatch: pytest.MonkeyPatch) -> None:
    site = generate_site(site_id, seed=4, size_m=10.0)
    new = build_site_map(site, spacing_m=5.0).tmap
    with monkeypatch.context() as m:
        m.setattr(integrator, "carve_free", _legacy_carve)
        m.setattr(integrator, "inside_mask", lambda state, window, threads: legacy.inside_mask(state, window))
        m.setattr(integrator, "signed_distance", legacy.signed_distance)
        old = build_site_map(site, spacing_m=5.0).tmap
    assert new.counts() == old.counts()
    assert new.counts()["free"] > 100_000 and new.counts()["occupied"] > 20_000
    np.testing.assert_array_equal(new.state, old.state)
    np.testing.assert_array_equal(new.sdf, old.sdf)
    np.testing.assert_array_equal(new.surface_points, old.surface_points)
    np.testing.assert_array_equal(new.surface_normals, old.surface_normals)
