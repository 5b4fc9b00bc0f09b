"""Goals drawn at chosen leg lengths on a site's drivable ground (server/sim/sites/goals.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.sim.site import FragilePatch
from server.sim.sites import generate_site
from server.sim.sites.goals import FRAGILE_CLEARANCE_M, SPREAD, goal_ground, pick_goals
from server.sim.sites.missions import MAP_MARGIN_M


@pytest.fixture(scope="module")
def site3():
    return generate_site(3, 11, 24.0)


def test_drivable_ground_is_inside_the_map_and_clear_of_fragile_patches(site3) -> None:
    xy = site3.drivable_xy
    assert xy is not None and xy.dtype == np.float32 and xy.shape[1] == 2 and len(xy) > 1000
    assert xy.min() >= MAP_MARGIN_M - 1e-4 and xy.max() <= site3.size_m - MAP_MARGIN_M + 1e-4
    assert site3.fragile, "the fixture site should have fragile patches"
    for p in site3.fragile:
        gap = np.hypot(xy[:, 0] - p.x, xy[:, 1] - p.y).min()
        assert gap >= p.radius_m + FRAGILE_CLEARANCE_M - 1e-4


def test_goal_ground_drops_points_near_a_patch() -> None:
    xy = np.array([[0.0, 0.0], [1.9, 0.0], [2.1, 0.0], [5.0, 5.0]])
    patch = FragilePatch(x=0.0, y=0.0, radius_m=0.5, break_load_n=1.0, depth_m=0.1)
    np.testing.assert_allclose(goal_ground(xy, [patch]), [[2.1, 0.0], [5.0, 5.0]])
    np.testing.assert_allclose(goal_ground(xy, []), xy)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31), count=st.integers(1, 3), lo=st.floats(3.0, 8.0),
       width=st.floats(0.5, 6.0))
def test_legs_lie_in_the_range_on_drivable_ground(site3, seed, count, lo, width) -> None:
    hi = lo + width
    goals = pick_goals(site3, np.random.default_rng(seed), count, lo, hi)
    assert len(goals) == count
    pts = np.array([site3.mission.start[:2], *goals])
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.all(legs >= lo - 1e-3) and np.all(legs <= hi + 1e-3)
    ground = site3.drivable_xy.astype(np.float64)
    for k, g in enumerate(goals, start=1):
        assert np.min(np.linalg.norm(ground - np.array(g), axis=1)) < 1e-3  # a block centre
        assert np.min(np.linalg.norm(pts[:k] - np.array(g), axis=1)) >= SPREAD * lo - 1e-3
    again = pick_goals(site3, np.random.default_rng(seed), count, lo, hi)
    assert again == goals


def test_bad_requests_say_what_to_change(site3) -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(InvalidInput, match="goal count"):
        pick_goals(site3, rng, 0, 5.0, 8.0)
    with pytest.raises(InvalidInput, match="0 < min <= max"):
        pick_goals(site3, rng, 1, 8.0, 5.0)
    with pytest.raises(InvalidInput, match="widen the leg range"):
        pick_goals(site3, rng, 1, 60.0, 70.0)  # longer than the 24 m site
    with pytest.raises(InvalidInput, match="no start or drivable ground"):
        pick_goals(replace(site3, drivable_xy=None), rng, 1, 5.0, 8.0)
