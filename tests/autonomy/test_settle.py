"""Settling (paper II-C) on real ESDF maps: contacts, windows, roll, reasons, modes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler, body_sphere_cover, settle
from server.autonomy.settle_types import MODE_ACTIVE, MODE_PASSIVE, SettleReason
from server.autonomy.terrain_map import UNOBSERVED, TerrainMap
from server.autonomy.transforms import matrix_to_rpy
from tests.autonomy.terrain_fixtures import smooth_heights

RES = 0.05
N = 121  # 6 m maps
SPEC = DEFAULT_SPEC


@pytest.fixture(scope="module")
def flat() -> TerrainMap:
    return TerrainMap.from_heightfield(np.zeros((N, N)), RES)


@pytest.fixture(scope="module")
def smooth() -> TerrainMap:
    return TerrainMap.from_heightfield(smooth_heights(N, RES, seed=7, amplitude_m=0.3), RES)


def _one(m: TerrainMap, x: float, y: float, yaw: float):  # noqa: ANN202
    return Settler(m, SPEC).settle(np.array([x]), np.array([y]), np.array([yaw]))


def test_flat_ground_is_level_and_window_matches_limb_limits(flat: TerrainMap) -> None:
    r = _one(flat, 3.0, 3.0, 0.7)
    assert r.reasons() == [SettleReason.OK]
    np.testing.assert_allclose(r.contacts_world[0, :, 2], 0.0, atol=2e-3)
    roll, pitch, yaw = matrix_to_rpy(r.world_from_rover[0, :3, :3])
    assert abs(roll) < 1e-6 and abs(pitch) < 1e-6 and yaw == pytest.approx(0.7)
    # Contacts at z=0 and R level: contact z in R = -body z, so the window is
    # [-retraction, -extension] (0.45 .. 1.05 m) and the pose sits at the nominal height.
    assert r.body_z_min_m[0] == pytest.approx(-SPEC.contact_z_min_retraction_m, abs=3e-3)
    assert r.body_z_max_m[0] == pytest.approx(-SPEC.contact_z_max_extension_m, abs=3e-3)
    assert r.world_from_rover[0, 2, 3] == pytest.approx(-SPEC.contact_z_nominal_m, abs=3e-3)
    assert r.mode[0] == MODE_PASSIVE
    # The footprint is rotated by yaw about gravity.
    c, s = math.cos(0.7), math.sin(0.7)
    fx, fy = SPEC.footprint_array.T
    np.testing.assert_allclose(r.contacts_world[0, :, 0], 3.0 + c * fx - s * fy, atol=1e-9)
    np.testing.assert_allclose(r.contacts_world[0, :, 1], 3.0 + s * fx + c * fy, atol=1e-9)


def test_step_under_one_side_rolls_by_atan_dz_over_track_and_is_active() -> None:
    dz = 0.3
    h = np.zeros((N, N))
    h[:, 61:] = dz  # y > 3.0 m is 0.3 m higher: the left wheels (limbs 1, 4) at yaw 0
    m = TerrainMap.from_heightfield(h, RES)
    r = _one(m, 3.0, 3.0, 0.0)
    assert r.reasons() == [SettleReason.OK]
    np.testing.assert_allclose(r.contacts_world[0, [0, 3], 2], dz, atol=3e-3)
    np.testing.assert_allclose(r.contacts_world[0, [1, 2], 2], 0.0, atol=3e-3)
    track = SPEC.footprint_array[0, 1] - SPEC.footprint_array[1, 1]
    roll, pitch, _ = matrix_to_rpy(r.world_from_rover[0, :3, :3])
    assert roll == pytest.approx(math.atan(dz / track), abs=5e-3)
    assert abs(pitch) < 1e-3
    assert r.contact_spread_m[0] == pytest.approx(dz, abs=5e-3)
    assert r.mode[0] == MODE_ACTIVE and SPEC.active_suspension_threshold_m < dz


def test_diagonal_blocks_twist_beyond_the_limb_stroke() -> None:
    # 0.7 m blocks under wheels 1 (3.55, 3.45) and 3 (2.45, 2.55): the contact plane stays
    # level, so the limbs alone must absorb 0.7 m, more than their 0.6 m stroke.
    h = np.zeros((N, N))
    h[67:76, 65:74] = 0.7
    h[45:54, 47:56] = 0.7
    m = TerrainMap.from_heightfield(h, RES)
    assert SPEC.limb_stroke_m < 0.7
    r = _one(m, 3.0, 3.0, 0.0)
    assert r.reasons() == [SettleReason.LIMB_SATURATION]
    np.testing.assert_allclose(r.contacts_world[0, :, 2], [0.7, 0.0, 0.7, 0.0], atol=3e-3)
    # A single 0.8 m block tilts the contact plane past the planning tilt limit instead.
    h1 = np.zeros((N, N))
    h1[67:76, 65:74] = 0.8
    assert _one(TerrainMap.from_heightfield(h1, RES), 3.0, 3.0, 0.0).reasons() == [SettleReason.TOO_STEEP]


def test_pillar_between_the_wheels_hits_the_chassis() -> None:
    h = np.zeros((N, N))
    h[56:65, 56:65] = 0.9  # under the chassis centre, clear of the wheels
    m = TerrainMap.from_heightfield(h, RES)
    r = _one(m, 3.0, 3.0, 0.0)
    np.testing.assert_allclose(r.contacts_world[0, :, 2], 0.0, atol=3e-3)
    assert r.reasons() == [SettleReason.BODY_COLLISION]
    # A lower pillar only raises the minimum body height.
    h[56:65, 56:65] = 0.6
    r2 = _one(TerrainMap.from_heightfield(h, RES), 3.0, 3.0, 0.0)
    assert r2.reasons() == [SettleReason.OK]
    bottom = r2.body_z_min_m[0] - SPEC.chassis_size_m[2] / 2
    assert 0.6 <= bottom <= 0.6 + 0.06  # clear, and not more than the cover's slack above
    assert r2.body_z_min_m[0] > -SPEC.contact_z_min_retraction_m


def test_ceiling_above_lowers_the_maximum_body_height() -> None:
    from tests.autonomy.terrain_fixtures import occupancy_map

    n, nz, zmin = 81, 50, -0.5
    z = zmin + np.arange(nz) * RES
    inside = np.broadcast_to(z <= 0.0, (n, n, nz)).copy()
    # A floating slab 1.2 m up over the chassis only (wheels stay clear of it).
    inside[34:47, 35:46, (z >= 1.20) & (z <= 1.3)] = True
    m = occupancy_map(inside, RES, (0.0, 0.0, zmin))
    r = _one(m, 2.0, 2.0, 0.0)
    assert r.reasons() == [SettleReason.OK]
    top = r.body_z_max_m[0] + SPEC.chassis_size_m[2] / 2
    assert 1.0 < top <= 1.2 + 1e-6  # the chassis top stays under the roof
    assert r.body_z_max_m[0] < -SPEC.contact_z_max_extension_m


def test_steep_ramp_is_too_steep() -> None:
    x = np.arange(N) * RES
    h = np.tile((np.tan(math.radians(30.0)) * x)[:, None], (1, N))
    m = TerrainMap.from_heightfield(h, RES)
    assert _one(m, 3.0, 3.0, 0.0).reasons() == [SettleReason.TOO_STEEP]
    gentle = TerrainMap.from_heightfield(h * math.tan(math.radians(10)) / math.tan(math.radians(30)), RES)
    r = _one(gentle, 3.0, 3.0, 0.0)
    assert r.reasons() == [SettleReason.OK]
    assert matrix_to_rpy(r.world_from_rover[0, :3, :3])[1] == pytest.approx(-math.radians(10), abs=2e-3)


def test_unobserved_ground_fails_and_outside_map_is_reported(flat: TerrainMap) -> None:
    m = TerrainMap(flat.resolution_m, flat.origin, flat.sdf.copy(), flat.state.copy(), flat.truncation_m)
    m.state[60:90, 60:90, :] = UNOBSERVED  # x, y in [3.0, 4.5)
    r = Settler(m, SPEC).settle(np.array([3.5, 1.5, 5.8]), np.array([3.5, 1.5, 3.0]), np.zeros(3))
    assert r.reasons() == [SettleReason.UNOBSERVED, SettleReason.OK, SettleReason.OUTSIDE_MAP]


def test_bad_inputs_raise(flat: TerrainMap) -> None:
    with pytest.raises(InvalidInput, match="finite"):
        settle(flat, SPEC, [np.nan], [1.0], [0.0])


def test_body_cover_spheres_contain_the_box() -> None:
    centres, radius = body_sphere_cover(SPEC, 0.15)
    rng = np.random.default_rng(0)
    half = np.asarray(SPEC.chassis_size_m) / 2
    pts = rng.uniform(-half, half, size=(2000, 3))
    d = np.linalg.norm(pts[:, None, :] - centres[None], axis=2).min(axis=1)
    assert (d <= radius + 1e-12).all()


@settings(max_examples=40, deadline=None)
@given(x=st.floats(1.2, 4.8), y=st.floats(1.2, 4.8), yaw=st.floats(-math.pi, math.pi))
def test_settled_contacts_touch_the_surface(smooth: TerrainMap, x: float, y: float, yaw: float) -> None:
    r = _one(smooth, x, y, yaw)
    assert r.ok[0], r.reasons()
    gap = smooth.distance(r.wheel_centres_world[0]) - SPEC.wheel_radius_m
    assert np.all(np.abs(gap) < 0.006)
    zr = (np.linalg.inv(r.world_from_rover[0]) @ np.c_[r.contacts_world[0], np.ones(4)].T)[2]
    lo, hi = SPEC.contact_z_max_extension_m, SPEC.contact_z_min_retraction_m
    assert np.all(zr >= lo - 1e-6) and np.all(zr <= hi + 1e-6)
    assert r.body_z_min_m[0] <= r.world_from_rover[0, 2, 3] <= r.body_z_max_m[0]


def test_batched_equals_one_by_one(smooth: TerrainMap) -> None:
    rng = np.random.default_rng(3)
    x, y, a = rng.uniform(0.5, 5.5, 50), rng.uniform(0.5, 5.5, 50), rng.uniform(-3, 3, 50)
    s = Settler(smooth, SPEC)
    batch = s.settle(x, y, a)
    for i in range(0, 50, 7):
        one = s.settle(x[i:i + 1], y[i:i + 1], a[i:i + 1])
        assert one.reason[0] == batch.reason[i]
        if one.ok[0]:
            np.testing.assert_allclose(one.world_from_rover[0], batch.world_from_rover[i])
    assert s.settles == 50 + len(range(0, 50, 7))
