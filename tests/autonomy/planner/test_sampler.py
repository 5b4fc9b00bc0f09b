"""Surface sampler: informed-set restriction and the active-suspension sample share."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.planner.sampler import StateValidity, SurfaceSampler
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap

BOUNDS = ((0.0, 0.0), (10.0, 10.0))


def _sampler(tmap: TerrainMap, seed: int, keep: float = 1.0) -> SurfaceSampler:
    validity = StateValidity(Settler(tmap, DEFAULT_SPEC), modes=2)
    return SurfaceSampler(tmap, validity, np.random.default_rng(seed), perturb_m=0.05, bounds_xy=BOUNDS,
                          active_keep=keep)


def test_informed_samples_lie_in_the_ellipse_of_the_best_cost(bumpy_map: TerrainMap) -> None:
    s = _sampler(bumpy_map, 0)
    start, goal, cost = (2.0, 2.0), (7.0, 3.0), 6.0
    s.restrict_to_informed(start, goal, cost)
    x, y, _ = s.candidates(4000)
    d = np.hypot(x - start[0], y - start[1]) + np.hypot(x - goal[0], y - goal[1])
    assert np.mean(d <= cost) > 0.9 and d.max() <= cost + 0.5  # the ellipse is 15 % of the map
    valid = [s.next_valid() for _ in range(200)]
    vd = [np.hypot(v[0] - start[0], v[1] - start[1]) + np.hypot(v[0] - goal[0], v[1] - goal[1]) for v in valid if v]
    assert len(vd) == 200 and max(vd) <= cost + 0.5
    s.clear_informed()
    x, y, _ = s.candidates(4000)
    d = np.hypot(x - start[0], y - start[1]) + np.hypot(x - goal[0], y - goal[1])
    assert np.mean(d > cost) > 0.5  # the whole map again


def test_active_keep_thins_out_active_samples(bumpy_map: TerrainMap) -> None:
    settler = Settler(bumpy_map, DEFAULT_SPEC)

    def active_share(keep: float) -> float:
        s = _sampler(bumpy_map, 3, keep)
        pts = np.array([s.next_valid() for _ in range(1500)])
        return float((settler.settle(pts[:, 0], pts[:, 1], pts[:, 2]).mode == 1).mean())

    full, thin = active_share(1.0), active_share(0.2)
    assert full > 0.1
    assert thin < 0.6 * full
    with pytest.raises(InvalidInput, match="active_keep"):
        _sampler(bumpy_map, 0, keep=0.0)
