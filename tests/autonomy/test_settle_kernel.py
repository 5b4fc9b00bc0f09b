"""The compiled settle (``settle_kernel``) against the numpy reference, field by field."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy import settle_kernel as sk
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.settle_types import SettleReason
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.terrain_fixtures import smooth_heights, undercut_map

FIELDS = ("world_from_rover", "contacts_world", "body_z_min_m", "body_z_max_m", "contact_spread_m",
          "wheel_centres_world")


def _poses(s: Settler, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = s.lookup.bounds_min[:2] - 0.3, s.lookup.bounds_max[:2] + 0.3  # some outside the map
    return rng.uniform(lo[0], hi[0], n), rng.uniform(lo[1], hi[1], n), rng.uniform(-np.pi, np.pi, n)


@pytest.mark.parametrize("name", ["rough", "undercut"])
def test_compiled_settle_equals_the_reference(name: str) -> None:
    m = (TerrainMap.from_heightfield(smooth_heights(121, 0.05, seed=3, amplitude_m=0.5), 0.05)
         if name == "rough" else undercut_map())
    s = Settler(m, DEFAULT_SPEC)
    x, y, yaw = _poses(s, 3000, seed=1)
    ref, new = s.settle_reference(x, y, yaw), s.settle(x, y, yaw)
    np.testing.assert_array_equal(new.reason, ref.reason)
    np.testing.assert_array_equal(new.mode, ref.mode)
    assert len(set(ref.reason.tolist())) >= 3  # several outcomes, not only OK
    for f in FIELDS:
        np.testing.assert_allclose(getattr(new, f), getattr(ref, f), rtol=0, atol=1e-12, err_msg=f)


def test_small_batches_equal_one_big_batch() -> None:
    s = Settler(TerrainMap.from_heightfield(smooth_heights(81, 0.05, seed=2, amplitude_m=0.3), 0.05),
                DEFAULT_SPEC)
    x, y, yaw = _poses(s, 200, seed=4)
    big = s.settle(x, y, yaw)
    parts = [s.settle(x[k:k + 20], y[k:k + 20], yaw[k:k + 20]) for k in range(0, 200, 20)]
    np.testing.assert_array_equal(np.concatenate([p.reason for p in parts]), big.reason)
    np.testing.assert_array_equal(np.concatenate([p.body_z_min_m for p in parts]), big.body_z_min_m)
    assert s.settles == 400


def test_kernel_reason_codes_are_the_settle_reasons() -> None:
    assert (sk.R_OK, sk.R_UNOBSERVED, sk.R_LIMB, sk.R_BODY, sk.R_OVERHANG, sk.R_STEEP, sk.R_OUTSIDE) == (
        SettleReason.OK, SettleReason.UNOBSERVED, SettleReason.LIMB_SATURATION, SettleReason.BODY_COLLISION,
        SettleReason.OVERHANG, SettleReason.TOO_STEEP, SettleReason.OUTSIDE_MAP)
