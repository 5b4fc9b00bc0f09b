"""The stratified sampler: allocation, determinism from the seed, geometry, coverage."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.campaign.conservatism.hazards import hazard_map
from server.campaign.conservatism.sampler import (
    EDGE_MARGIN_M,
    MotionSample,
    allocate,
    stratified_samples,
)
from server.sim.site import FragilePatch
from server.sim.sites.scenarios import flat_site, step_site


def test_allocation_shares_evenly_remainder_first() -> None:
    assert allocate(7, ["face", "step", "flat"]) == {"face": 3, "step": 2, "flat": 2}
    assert allocate(2, ["face", "step", "flat"]) == {"face": 1, "step": 1, "flat": 0}
    with pytest.raises(InvalidInput, match="no hazard class"):
        allocate(3, [])


@pytest.fixture(scope="module")
def hmap():  # type: ignore[no-untyped-def]
    site = step_site(0.3, size_m=12.0)
    site.fragile = (FragilePatch(8.0, 3.5, 0.4, 300.0, 0.1),)
    return hazard_map(site, SPEC)


def test_samples_cover_every_stratum_and_hit_it(hmap) -> None:  # type: ignore[no-untyped-def]
    samples = stratified_samples(hmap, SPEC, 12, seed=7)
    assert [s.index for s in samples] == list(range(12))
    assert [s.stratum for s in samples] == ["fragile"] * 4 + ["face"] * 4 + ["flat"] * 4
    # a sample aims at a node of its stratum inside its swept footprint, so it covers it
    assert all(s.hazards[s.stratum] for s in samples if s.stratum != "flat")
    assert [s.hazard for s in samples[:8]] == [s.stratum for s in samples[:8]]
    for s in samples:
        assert 0.5 <= s.length_m <= 1.5
        pts = np.array([s.start_xy, s.end_xy])
        assert pts.min() >= EDGE_MARGIN_M and pts.max() <= 12.0 - EDGE_MARGIN_M
        assert s.heading_rad == pytest.approx(math.atan2(s.end_xy[1] - s.start_xy[1], s.end_xy[0] - s.start_xy[0]))
        assert MotionSample.from_dict(s.to_dict()) == s


def test_the_seed_decides_the_samples(hmap) -> None:  # type: ignore[no-untyped-def]
    a = stratified_samples(hmap, SPEC, 6, seed=11)
    assert a == stratified_samples(hmap, SPEC, 6, seed=11)
    assert a != stratified_samples(hmap, SPEC, 6, seed=12)


def test_bad_inputs() -> None:
    hm = hazard_map(flat_site(6.0), SPEC)
    for k in (0, -1, True, 2.5):
        with pytest.raises(InvalidInput, match="--samples"):
            stratified_samples(hm, SPEC, k, seed=0)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="too small"):
        stratified_samples(hazard_map(flat_site(5.0), SPEC), SPEC, 2, seed=0)
