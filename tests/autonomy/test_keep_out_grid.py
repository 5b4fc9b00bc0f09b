"""Keep-outs as an overlay on one Settler's grids, against a Settler built on the map copy
with the pillars written in (``apply_keep_outs``): equal bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.recovery import KeepOut, apply_keep_outs
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.terrain_fixtures import smooth_heights

FIELDS = ("reason", "mode", "world_from_rover", "contacts_world", "body_z_min_m", "body_z_max_m",
          "contact_spread_m", "wheel_centres_world")
KEEP_OUTS = (KeepOut(2.0, 2.2, 0.45, 0.9, "hub_snag"), KeepOut(2.6, 2.5, 0.3, 0.7, "hub_snag"),
             KeepOut(0.1, 4.4, 0.5, 0.8, "edge"))  # two that overlap, one over the map's edge


@pytest.fixture(scope="module")
def rough() -> TerrainMap:
    return TerrainMap.from_heightfield(smooth_heights(91, 0.05, seed=3, amplitude_m=0.3), 0.05)


def test_overlay_settles_as_the_map_copy(rough: TerrainMap) -> None:
    base = Settler(rough, DEFAULT_SPEC)
    view = base.with_keep_outs(KEEP_OUTS)
    fresh = Settler(apply_keep_outs(rough, KEEP_OUTS), DEFAULT_SPEC)
    np.testing.assert_array_equal(view.tables.rest, fresh.tables.rest)
    np.testing.assert_array_equal(view.tables.undercut, fresh.tables.undercut)
    assert view.tables.sdf is base.tables.sdf  # the 3-D grids are shared, not copied
    rng = np.random.default_rng(7)
    n = 4000
    x, y, yaw = rng.uniform(0.0, 4.5, n), rng.uniform(0.0, 4.5, n), rng.uniform(-np.pi, np.pi, n)
    a, b, c = view.settle(x, y, yaw), fresh.settle(x, y, yaw), base.settle(x, y, yaw)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    changed = int((a.reason != c.reason).sum())
    assert changed > 200  # the pillars matter here...
    assert int(a.ok.sum()) < int(c.ok.sum())  # ...they only take poses away on this map
    assert base.with_keep_outs(()) is base and view.with_keep_outs(()) is base
    assert view.base is base and base.base is base


def test_overlay_motion_verdicts_equal_the_map_copy(rough: TerrainMap) -> None:
    from server.autonomy.planner.motion import MotionChecker

    base = Settler(rough, DEFAULT_SPEC)
    view = base.with_keep_outs(KEEP_OUTS[:2])
    fresh = Settler(apply_keep_outs(rough, KEEP_OUTS[:2]), DEFAULT_SPEC)
    rng = np.random.default_rng(3)
    starts = np.column_stack([rng.uniform(0.8, 3.7, 400), rng.uniform(0.8, 3.7, 400), rng.uniform(-3, 3, 400)])
    ends = starts + np.column_stack([rng.uniform(-1.5, 1.5, (400, 2)), rng.uniform(-1, 1, 400)])
    ends[:, 2] = np.arctan2(np.sin(ends[:, 2]), np.cos(ends[:, 2]))
    ok_view = MotionChecker(view, 2).check_batch(starts, ends)
    ok_fresh = MotionChecker(fresh, 2).check_batch(starts, ends)
    ok_base = MotionChecker(base, 2).check_batch(starts, ends)
    np.testing.assert_array_equal(ok_view, ok_fresh)
    assert (ok_base & ~ok_view).sum() > 5  # motions the keep-outs block


def test_bad_keep_out_is_refused(rough: TerrainMap) -> None:
    base = Settler(rough, DEFAULT_SPEC)
    with pytest.raises(InvalidInput, match="radius_m > 0"):
        base.with_keep_outs([KeepOut(1.0, 1.0, -0.2, 0.5)])
    with pytest.raises(InvalidInput, match="finite"):
        base.with_keep_outs([KeepOut(float("nan"), 1.0, 0.2, 0.5)])
