"""Faces taller than the step a wheel climbs, as the settled wheel meets them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.rover_spec import CALIBRATION_PROVENANCE
from server.autonomy.rover_spec import DEFAULT_SPEC as CALIBRATED
from server.autonomy.settle import Settler
from server.autonomy.settle_types import MODE_ACTIVE, MODE_PASSIVE
from server.autonomy.terrain_map import TerrainMap
from server.autonomy.wheel_climb import steep_climbs, step_limits_m

DEFAULT_SPEC = dataclasses.replace(CALIBRATED, face_slope_deg=35.0, step_climb_active_m=0.15,
                                   hub_clearance_m=-math.inf)
"""The face rule's numbers these cases are drawn for (the 35 deg, 0.15 m of the simulator
measurements), hub test off: the rule is tested on its own; the calibration's fitted (and
backed-off) numbers in the last test."""
H = DEFAULT_SPEC.step_climb_active_m
RUN = 2 * DEFAULT_SPEC.wheel_diameter_m  # the tall window
STEEP_RUN = DEFAULT_SPEC.wheel_radius_m + 0.05  # MotionChecker.steep_run_m at 5 cm pose spacing
STEEP = float(np.tan(np.radians(DEFAULT_SPEC.face_slope_deg))) * STEEP_RUN


def _one_wheel(z: np.ndarray, spacing: float = 0.05) -> np.ndarray:
    """(K, 1, 3) contacts of one wheel driving along +x at ``spacing`` with heights z."""
    k = len(z)
    return np.stack([np.arange(k) * spacing, np.zeros(k), np.asarray(z, float)], axis=1)[:, None, :]


def _reference(z: np.ndarray, spacing: float = 0.05) -> bool:
    """Brute force: some window of <= RUN rising more than H holds a steep part (a rise of
    more than STEEP within <= STEEP_RUN starting inside the window)."""
    k = len(z)
    steep = [any(z[j + m] - z[j] > min(STEEP, H) for m in range(1, 13) if j + m < k and m * spacing <= STEEP_RUN + 1e-9)
             for j in range(k)]
    return any(z[i + lag] - z[i] > H and any(steep[i:i + lag])
               for i in range(k) for lag in range(1, 13) if i + lag < k and lag * spacing <= RUN + 1e-9)


@settings(max_examples=60, deadline=None)
@given(h=st.floats(0.0, 0.6), width=st.floats(0.0, 1.5), bump=st.floats(0.0, 0.2))
def test_a_face_is_flagged_exactly_when_tall_and_steep(h: float, width: float, bump: float) -> None:
    """A ramp of height h over ``width`` (plus a small bump on top of it): flagged exactly as
    the brute-force definition says; a vertical face taller than H always, a slope
    gentler than face_slope_deg never."""
    x = np.arange(0.0, 3.0, 0.05)
    z = np.clip((x - 1.0) / max(width, 1e-9), 0.0, 1.0) * h + bump * (np.abs(x - 2.5) < 0.06)
    flags = steep_climbs(_one_wheel(z), H, RUN, steep_rise_m=STEEP, steep_run_m=STEEP_RUN)
    assert bool(flags.any()) == _reference(z)
    if bump == 0.0 and width <= 0.05 and h > H + 1e-6:
        assert flags.any()  # a vertical face taller than H
    if bump == 0.0 and h / max(width, 1e-9) < 0.95 * STEEP / STEEP_RUN:
        assert not flags.any()  # a slope, however long
    if h + bump <= H:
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


def test_a_window_uses_the_step_of_the_mode_driven_at_its_ends() -> None:
    """A 0.13 m face: above the locked-limbs step (0.10 m), below the active one (0.15 m)."""
    z = np.r_[np.zeros(10), np.full(10, 0.13)]
    c = _one_wheel(z)
    passive = step_limits_m(np.full(20, MODE_PASSIVE), DEFAULT_SPEC.step_climb_passive_m, H)
    active = step_limits_m(np.full(20, MODE_ACTIVE), DEFAULT_SPEC.step_climb_passive_m, H)
    kw = {"steep_rise_m": STEEP, "steep_run_m": STEEP_RUN}
    assert steep_climbs(c, passive, RUN, **kw).any()
    assert not steep_climbs(c, active, RUN, **kw).any()
    mixed = passive.copy()
    mixed[10:] = H  # active at the top of the face (as settling finds it): the larger cap
    assert not steep_climbs(c, mixed, RUN, **kw).any()
    with pytest.raises(InvalidInput, match="one per pose"):
        steep_climbs(c, np.full(7, H), RUN)  # one limit per pose, or one for all


def test_a_face_just_above_the_locked_limbs_step_is_a_face() -> None:
    """0.11 m: above the 0.10 m step, but less than the steep-part rise at 35 deg (0.12 m
    per 0.175 m); the steep part is judged against the lower of the two."""
    assert STEEP > 0.11 > DEFAULT_SPEC.step_climb_passive_m
    c = _one_wheel(np.r_[np.zeros(10), np.full(10, 0.11)])
    passive = step_limits_m(np.full(20, MODE_PASSIVE), DEFAULT_SPEC.step_climb_passive_m, H)
    assert steep_climbs(c, passive, RUN, steep_rise_m=STEEP, steep_run_m=STEEP_RUN).any()


@pytest.mark.parametrize(("height", "valid"), [(0.08, True), (0.14, True), (0.17, False), (0.30, False)])
def test_motion_across_a_wall_is_refused_only_above_the_step_a_wheel_climbs(height: float, valid: bool) -> None:
    """A straight motion across a vertical wall. The 0.14 m wall is driven with active
    suspension (its 0.15 m step); the 0.30 m wall's smoothed per-step rise stays under the
    conformable feature height, so only the face check refuses it."""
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
        assert "taller than the step it can climb" in res.failure
        steps = np.diff(res.result.contacts_world[..., 2], axis=0)
        assert np.nanmax(steps) <= DEFAULT_SPEC.conformable_feature_m  # the per-step test lets it pass
    else:
        assert res.result.mode.max() == (MODE_ACTIVE if height > DEFAULT_SPEC.step_climb_passive_m
                                         else MODE_PASSIVE)


@pytest.mark.parametrize(("height", "valid"), [(0.08, True), (0.12, True), (0.14, False)])
def test_the_fitted_step_refuses_a_wall_the_default_drives(height: float, valid: bool) -> None:
    """With the fitted ``step_climb_active_m`` (0.125 m, backed off: the default stays 0.15 m)
    a 0.14 m wall is refused."""
    fitted = CALIBRATION_PROVENANCE["step_climb_active_m"]["fitted"]
    assert fitted == 0.125 and CALIBRATED.step_climb_active_m == 0.15
    spec = dataclasses.replace(CALIBRATED, step_climb_active_m=0.125, face_slope_deg=25.0)
    n = 161
    hf = np.zeros((n, n))
    hf[np.arange(n) * 0.05 > 4.0, :] = height
    checker = MotionChecker(Settler(TerrainMap.from_heightfield(hf, 0.05), spec), 2)
    ok, _, why = checker.verdict((2.0, 4.0, 0.0), (5.5, 4.0, 0.0))
    assert ok == valid, why
    if not valid:
        assert "taller than the step" in why
