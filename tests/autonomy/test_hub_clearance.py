"""The hub-clearance test of the motion checker: a hub touching a kerb is rejected, flat
ground is not, and the compiled kernel agrees with the numpy reference."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.hub_clearance import axle_directions, hub_clearances, hub_offsets_m
from server.autonomy.planner import motion_kernel as mk
from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.motion_equivalence import compare, random_motions
from server.autonomy.rover_spec import CALIBRATION_PROVENANCE, DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.planner.maps import RES, bumpy_heights
from tests.autonomy.terrain_fixtures import KERB_Y_M, kerb_map

OFF = dataclasses.replace(DEFAULT_SPEC, hub_clearance_m=-math.inf)
"""The checker without the hub test (the code before it)."""
ON = dataclasses.replace(DEFAULT_SPEC, hub_clearance_m=CALIBRATION_PROVENANCE["hub_clearance_m"]["fitted"])  # type: ignore[arg-type]
"""The checker with the hub test at its fitted margin (0.0 m; the default is off, backed off
for planning success: ``CALIBRATION_PROVENANCE``)."""
ALONG_KERB = ((0.9, KERB_Y_M, 0.0), (2.4, KERB_Y_M, 0.0))
BESIDE_KERB = ((0.9, 1.0, 0.0), (2.4, 1.0, 0.0))


@pytest.fixture(scope="module")
def kerb() -> TerrainMap:
    return kerb_map()


@pytest.fixture(scope="module")
def bumpy() -> TerrainMap:
    """The planner tests' map of 25 smooth mounds."""
    return TerrainMap.from_heightfield(bumpy_heights(10.0, seed=4, count=25, smooth=True), RES)


@pytest.mark.parametrize("mode", ["passive", "active"])
def test_a_hub_on_a_kerb_is_rejected_where_the_old_checker_accepted(kerb: TerrainMap, mode: str) -> None:
    old = MotionChecker(Settler(kerb, OFF), 1, single_mode=mode)
    new = MotionChecker(Settler(kerb, ON), 1, single_mode=mode)
    assert old.verdict(*ALONG_KERB)[0]  # the sphere wheels settle fine beside the kerb
    ok, cost, why = new.verdict(*ALONG_KERB)
    assert (ok, cost, why) == (False, math.inf, mk.FAILURE_TEXT[mk.F_HUB])
    assert new.check_reference(*ALONG_KERB).failure == why
    code, pose = new.verdict_code(*ALONG_KERB)[2:]
    assert code == mk.F_HUB and pose >= 0
    # the same motion 1 m away on flat ground is still accepted, at the old cost
    assert new.verdict(*BESIDE_KERB)[:2] == old.verdict(*BESIDE_KERB)[:2]
    assert new.verdict(*BESIDE_KERB)[0]
    # a kerb 0.20 m inboard (0.09 m clear of the hubs' inner ends) is no hazard
    far = MotionChecker(Settler(kerb_map(inset_m=0.20), ON), 1, single_mode=mode)
    assert far.verdict(*ALONG_KERB)[0]


def test_the_kerb_leaves_the_left_hubs_no_clearance(kerb: TerrainMap) -> None:
    settler = Settler(kerb, DEFAULT_SPEC)
    xs = np.array([1.0, 2.0, 3.2])  # front-left wheel before, on and past the kerb's x range
    res = settler.settle(xs, np.full(3, KERB_Y_M), np.zeros(3))
    c = hub_clearances(settler.lookup, res.wheel_centres_world, res.world_from_rover[:, :3, :3],
                       np.zeros(3), np.zeros(3, dtype=np.int8), DEFAULT_SPEC)
    flat = DEFAULT_SPEC.wheel_radius_m - DEFAULT_SPEC.hub_radius_m  # 0.055 m on level ground
    assert (c[1, [0, 3]].min(axis=1) < 0.0).all()  # both left hubs: the kerb within a hub radius
    assert c[1, [1, 2]].min() == pytest.approx(flat, abs=0.003)  # right wheels on flat ground
    assert c[2].min() == pytest.approx(flat, abs=0.003)  # past the kerb
    assert c[1, [0, 3]].min() < ON.hub_clearance_m  # so the fitted test rejects the kerb


def test_probe_offsets_are_inboard_along_the_axle() -> None:
    off = hub_offsets_m(DEFAULT_SPEC)
    assert off.shape == (4, 2)
    np.testing.assert_allclose(off[0], [-0.065, -0.095])  # limb 1, left: inboard is -y
    np.testing.assert_allclose(off[1], [0.065, 0.095])
    rot = np.eye(3)[None].repeat(2, axis=0)
    rot[0] = [[1, 0, 0], [0, math.cos(0.3), -math.sin(0.3)], [0, math.sin(0.3), math.cos(0.3)]]  # rolled
    ax = axle_directions(rot, np.array([0.0, 0.0]), np.array([0, 1]))
    np.testing.assert_allclose(ax[0], [0.0, math.cos(0.3), math.sin(0.3)])  # passive: tilted with the body
    np.testing.assert_allclose(ax[1], [0.0, 1.0, 0.0])  # active: level


@settings(max_examples=25, deadline=None)
@given(x=st.floats(1.0, 3.0), y=st.floats(1.0, 3.0), yaw=st.floats(-math.pi, math.pi),
       tilt=st.floats(-0.2, 0.2))
def test_on_a_plane_the_passive_clearance_is_the_wheel_minus_the_hub_radius(x: float, y: float, yaw: float,
                                                                            tilt: float) -> None:
    settler = _plane_settler(round(tilt, 2))
    res = settler.settle(np.array([x]), np.array([y]), np.array([yaw]))
    assert bool(res.ok[0])
    c = hub_clearances(settler.lookup, res.wheel_centres_world, res.world_from_rover[:, :3, :3],
                       np.array([yaw]), np.zeros(1, dtype=np.int8), DEFAULT_SPEC)
    # locked limbs: the axles lie in the plane's slope, so every probe is a wheel radius up
    np.testing.assert_allclose(c, DEFAULT_SPEC.wheel_radius_m - DEFAULT_SPEC.hub_radius_m, atol=0.004)


_PLANES: dict[float, Settler] = {}


def _plane_settler(slope: float) -> Settler:
    """A settler on a 4 m plane tilted ``slope`` (rise per metre) along x."""
    if slope not in _PLANES:
        res = 0.05
        n = 81
        x = np.arange(n) * res
        heights = np.repeat((slope * x)[:, None], n, axis=1)
        _PLANES[slope] = Settler(TerrainMap.from_heightfield(heights, res), DEFAULT_SPEC)
    return _PLANES[slope]


@pytest.mark.parametrize(("modes", "single"), [(2, "passive"), (1, "passive"), (1, "active")])
def test_kernel_equals_the_reference_with_the_hub_test_on(bumpy: TerrainMap, modes: int, single: str) -> None:
    spec = dataclasses.replace(DEFAULT_SPEC, hub_clearance_m=0.04)
    checker = MotionChecker(Settler(bumpy, spec), modes, single_mode=single)
    starts, ends = random_motions(checker, 120, seed=5, max_length_m=3.0)
    out = compare(checker, starts, ends)
    assert out.false_accepts == [] and out.false_rejects == []
    assert out.max_cost_error < 1e-9
    codes = [checker.verdict_code(tuple(a), tuple(b))[2] for a, b in zip(starts, ends, strict=True)]
    if single == "passive" and modes == 1:
        return  # locked limbs refuse the mounds before the hubs are looked at
    assert codes.count(mk.F_HUB) >= 5 and out.reference_valid >= 5  # both outcomes exercised
