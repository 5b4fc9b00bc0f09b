"""Directional overhang detection on an undercut plate (site-3-like)."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.hazards import overhang_steps, under_overhang
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.terrain_fixtures import undercut_map

SPEC = DEFAULT_SPEC


@pytest.fixture(scope="module")
def undercut() -> TerrainMap:
    return undercut_map()


def test_gap_under_the_plate_is_an_overhang_and_open_ground_is_not(undercut: TerrainMap) -> None:
    s = Settler(undercut, SPEC)
    pts = np.array([[4.5, 4.0, 0.20], [3.0, 4.0, 0.20], [5.0, 4.0, 0.6], [7.0, 4.0, 0.5]])
    np.testing.assert_array_equal(under_overhang(s.lookup, pts), [True, False, False, False])


def test_driving_a_wheel_under_the_edge_is_flagged_only_in_that_direction(undercut: TerrainMap) -> None:
    s = Settler(undercut, SPEC)
    xs = np.arange(2.0, 7.3, 0.05)
    fwd = s.settle(xs, np.full_like(xs, 4.0), np.zeros_like(xs))
    assert fwd.ok.all()
    flags = overhang_steps(s.lookup, fwd.contacts_world, SPEC.wheel_radius_m)
    hit = xs[flags]
    # Front wheels reach the lip (x=4) when R is at 4 - 0.55 - r; the rear ones 1.1 m later.
    front = 4.0 - SPEC.footprint_array[0, 0]
    near_front = np.abs(hit - front) < 0.2
    near_rear = np.abs(hit - front - 2 * SPEC.footprint_array[0, 0]) < 0.2
    assert np.all(near_front | near_rear)
    assert near_front.any() and near_rear.any()
    back = s.settle(xs[::-1], np.full_like(xs, 4.0), np.full_like(xs, np.pi))
    assert back.ok.all()  # settling alone decides the way down: every pose settles
    assert not overhang_steps(s.lookup, back.contacts_world, SPEC.wheel_radius_m).any()


def test_motion_checker_rejects_the_approach_under_the_lip_and_accepts_the_ramp(undercut: TerrainMap) -> None:
    mc = MotionChecker(Settler(undercut, SPEC), modes=2)
    bad = mc.check((2.0, 4.0, 0.0), (5.0, 4.0, 0.0))
    assert not bad.valid and "overhang" in bad.failure
    good = mc.check((7.3, 4.0, np.pi), (5.0, 4.0, np.pi))  # up the ramp onto the plate
    assert good.valid, good.failure
    off = mc.check((5.0, 4.0, np.pi), (2.0, 4.0, np.pi))  # off the lip: settling decides
    assert off.valid == bool(off.result.ok.all()), off.failure
    assert off.valid


@pytest.fixture(scope="module")
def surveyed_undercut() -> tuple[TerrainMap, dict]:
    from server.sim.site_map import build_site_map
    from server.sim.sites.scenarios import undercut_site

    site = undercut_site(size_m=10.0)
    return build_site_map(site, seed=0).tmap, dict(site.stats)


def test_surveyed_undercut_site_rejects_the_approach_under_the_plate(surveyed_undercut: tuple[TerrainMap, dict]) -> None:
    tmap, st = surveyed_undercut
    mc = MotionChecker(Settler(tmap, SPEC), modes=2)
    y = 5.0
    under = mc.check((st["edge_x_m"] - 2.0, y, 0.0), (st["edge_x_m"] + 1.0, y, 0.0))
    assert not under.valid and "overhang" in under.failure
    # From the plateau the same ground is left over the lip: settling decides, and it settles.
    off = mc.check((st["face_x_m"] + 0.5, y, np.pi), (st["edge_x_m"] - 2.0, y, np.pi))
    assert off.valid, off.failure
    # Up the ramp onto the plateau, towards the lip from above.
    ramp = mc.check((st["ramp_side_start"][0], y, np.pi), (st["face_x_m"] + 0.5, y, np.pi))
    assert ramp.valid, ramp.failure
