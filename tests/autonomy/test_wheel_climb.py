"""Faces above the conformable feature height, as the settled wheel meets them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.planner.motion import MotionChecker
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from server.autonomy.wheel_climb import steep_climbs

H = DEFAULT_SPEC.conformable_feature_m
RUN = DEFAULT_SPEC.wheel_diameter_m


def _one_wheel(z: np.ndarray, spacing: float = 0.05) -> np.ndarray:
    """(K, 1, 3) contacts of one wheel driving along +x at ``spacing`` with heights z."""
    k = len(z)
    return np.stack([np.arange(k) * spacing, np.zeros(k), np.asarray(z, float)], axis=1)[:, None, :]


@settings(max_examples=40, deadline=None)
@given(h=st.floats(0.0, 1.0), width=st.floats(0.0, 1.0))
def test_a_rise_is_flagged_exactly_when_taller_than_h_within_a_wheel_diameter(h: float, width: float) -> None:
    """A ramp of height h over horizontal width: flagged iff h > H over a run <= RUN."""
    x = np.arange(0.0, 3.0, 0.05)
    z = np.clip((x - 1.0) / max(width, 1e-9), 0.0, 1.0) * h
    flags = steep_climbs(_one_wheel(z), H, RUN)
    # The rise seen within any window of <= RUN of travel (<= 6 steps of 5 cm here).
    best = max(float((z[lag:] - z[:-lag]).max()) for lag in range(1, 7) if lag * 0.05 <= RUN + 1e-9)
    assert bool(flags.any()) == (best > H)
    if width <= RUN - 0.05 and h > H + 1e-6:
        assert flags.any()  # a face: taller than H and steeper than H / RUN
    if h <= H:
        assert not flags.any()


def test_drops_nan_contacts_and_motion_boundaries_are_not_climbs() -> None:
    z = np.r_[np.full(10, 0.5), np.zeros(10)]
    assert not steep_climbs(_one_wheel(z), H, RUN).any()  # a drop
    z = np.r_[np.zeros(10), np.full(10, 0.5)]
    c = _one_wheel(z)
    assert steep_climbs(c, H, RUN)[9]
    c_nan = c.copy()
    c_nan[10:, :, 2] = np.nan
    assert not steep_climbs(c_nan, H, RUN).any()
    owner = np.r_[np.zeros(10, int), np.ones(10, int)]  # two motions meeting at the step
    assert not steep_climbs(c, H, RUN, same=owner).any()


@pytest.mark.parametrize(("height", "valid"), [(0.30, True), (0.36, True), (0.39, False)])
def test_motion_across_a_wall_is_refused_only_above_the_conformable_height(height: float, valid: bool) -> None:
    """A straight motion across a vertical wall: the smoothed per-step rise stays under H
    for all of these, so only the face check refuses the 0.39 m wall (1.56 wheel diameters)."""
    n = 161
    x = np.arange(n) * 0.05
    hf = np.zeros((n, n))
    hf[x > 4.0, :] = height
    tmap = TerrainMap.from_heightfield(hf, 0.05)
    checker = MotionChecker(Settler(tmap, DEFAULT_SPEC), 2)
    s0, s1 = (2.0, 4.0, 0.0), (5.5, 4.0, 0.0)
    res = checker.check(s0, s1)
    assert res.valid == valid, res.failure
    assert bool(checker.check_batch(np.array([s0]), np.array([s1]))[0]) == valid
    if not valid:
        assert "conformable feature height" in res.failure
        steps = np.diff(res.result.contacts_world[..., 2], axis=0)
        assert np.nanmax(steps) <= H  # the old per-step test alone let it pass
