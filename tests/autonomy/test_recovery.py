import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.recovery import (
    BackAway,
    KeepOut,
    RecoveryParams,
    apply_keep_outs,
    backoff_for_turn_m,
    clear_of_rover,
    keep_out_at_wheel,
    reverse_track,
)
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.terrain_map import OCCUPIED, TerrainMap
from server.autonomy.transforms import Pose


@pytest.fixture(scope="module")
def flat() -> TerrainMap:
    return TerrainMap.from_heightfield(np.zeros((81, 81)), 0.05)  # 4 m x 4 m, z = 0


def test_keep_out_pillar_is_solid_and_local(flat: TerrainMap) -> None:
    k = KeepOut(2.0, 2.0, 0.3, 0.4, "hub_snag")
    m = apply_keep_outs(flat, [k])
    assert m is not flat and flat.metadata.get("keep_outs") is None
    q = np.array([[2.0, 2.0, 0.2], [2.2, 2.0, 0.3], [2.0, 2.0, 0.6], [0.5, 0.5, 0.5]])
    d_old, d_new = flat.distance(q), m.distance(q)
    assert d_new[0] < 0 and d_new[1] < 0  # inside the pillar
    assert d_new[2] == pytest.approx(0.2, abs=0.06)  # 0.2 m above its top
    assert d_new[3] == pytest.approx(d_old[3])  # far away: unchanged
    assert np.allclose(flat.distance(q), d_old)  # input map untouched
    i, j = int(round(2.0 / 0.05)), int(round(2.0 / 0.05))
    assert (m.state[i, j] == OCCUPIED).sum() > (flat.state[i, j] == OCCUPIED).sum()
    assert m.metadata["keep_outs"][0]["kind"] == "hub_snag"
    assert apply_keep_outs(flat, []) is flat
    with pytest.raises(InvalidInput, match="radius_m"):
        apply_keep_outs(flat, [KeepOut(1.0, 1.0, 0.0, 1.0)])


def test_reverse_track_walks_back_exactly() -> None:
    track = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    r = reverse_track(track, Pose(2.5, 0.0, 0.0), 1.2)
    assert r[0] == pytest.approx([2.5, 0.0]) and r[-1] == pytest.approx([1.3, 0.0])
    # Shorter track: extended straight behind the rover (yaw 90 deg -> along -y).
    r = reverse_track(np.zeros((0, 2)), Pose.from_xyz_rpy(1, 1, 0, 0, 0, math.pi / 2), 0.8)
    assert r[-1] == pytest.approx([1.0, 0.2])


def test_reverse_track_ignores_the_jitter_of_a_stalled_rover() -> None:
    # Seen in a site-1 mission: the track's newest points zig-zagged 5-15 cm around the
    # stall, walking 0.8 m along them ended 0.26 m away, and the back-off stopped there.
    rng = np.random.default_rng(0)
    approach = np.stack([np.linspace(0.0, 3.0, 61), np.zeros(61)], 1)
    jitter = np.array([3.0, 0.0]) + rng.uniform(-0.12, 0.12, (12, 2))
    r = reverse_track(np.vstack([approach, jitter]), Pose(3.0, 0.0, 0.0), 0.8)
    assert np.linalg.norm(r[-1] - [3.0, 0.0]) == pytest.approx(0.8, abs=1e-6)
    assert r[-1][0] == pytest.approx(2.2, abs=0.15)  # back along the approach
    d = np.linalg.norm(r - [3.0, 0.0], axis=1)
    assert np.all(np.diff(d) > 0)


def test_back_away_reverses_along_the_track() -> None:
    p = RecoveryParams(backoff_m=0.8)
    track = np.stack([np.linspace(0, 3, 31), np.zeros(31)], 1)
    x, yaw, t = 3.0, 0.0, 0.0
    ba = BackAway(track, Pose(x, 0.0, 0.0), t, p, 0.15)
    while True:
        vx, wz, st = ba.update(Pose.from_xyz_rpy(x, 0.0, 0.0, 0, 0, yaw), t)
        if st != "backing":
            break
        assert vx < 0 and abs(wz) < 1e-9
        x += vx * math.cos(yaw) * 0.05
        t += 0.05
    assert st == "done" and 3.0 - 0.8 - 0.05 <= x <= 3.0 - 0.7 + 1e-9
    # A rover that cannot move times out.
    ba = BackAway(track, Pose(3.0, 0.0, 0.0), 0.0, p, 0.15)
    assert ba.update(Pose(3.0, 0.0, 0.0), p.backoff_timeout_s + 1.0)[2] == "failed"


def test_bad_recovery_params() -> None:
    with pytest.raises(InvalidInput, match="backoff_m"):
        RecoveryParams(backoff_m=0.0).validate()
    with pytest.raises(InvalidInput, match="max_recoveries"):
        RecoveryParams(max_recoveries=-1).validate()
    with pytest.raises(InvalidInput, match="max_backoff_m"):
        RecoveryParams(backoff_m=3.0).validate()
    with pytest.raises(InvalidInput, match="berth_m"):
        RecoveryParams(berth_m=float("nan")).validate()


def _sweep() -> float:
    return float(np.max(np.linalg.norm(SPEC.footprint_array, axis=1))) + SPEC.wheel_radius_m


@pytest.mark.parametrize("wheel", [0, 1, 2, 3, -1])
def test_the_back_off_leaves_room_to_turn_clear_of_the_keep_out(wheel: int) -> None:
    # After backing off (done at 90 % of the distance), the pillar's near edge must lie
    # beyond the circle the wheels sweep in a turn on the spot, or the replan cannot start.
    # A rear-wheel snag needs a longer back-off than the 1.2 m minimum.
    p = RecoveryParams()
    at = Pose.from_xyz_rpy(5.0, 2.0, 0.75, 0.0, 0.0, 0.7)
    k = keep_out_at_wheel(SPEC, p, at, wheel, 0.1, 0.0, 1.75, "hub_snag")
    b = backoff_for_turn_m(SPEC, p, at, k)
    back = np.array([at.x, at.y]) - 0.9 * b * np.array([math.cos(at.yaw), math.sin(at.yaw)])
    edge = float(np.hypot(k.x - back[0], k.y - back[1])) - k.radius_m
    assert edge >= _sweep() + p.turn_margin_m - 1e-9, (wheel, edge, b)
    assert p.backoff_m <= b <= p.max_backoff_m
    if wheel in (2, 3):
        assert b > p.backoff_m


def test_keep_out_sits_just_ahead_of_the_offending_wheel() -> None:
    # Old code: a 0.5 m pillar 0.55 m ahead of R's centre, whichever wheel snagged; a
    # side wheel clipping a ridge's tip then lay at the pillar's edge, and the replan
    # passed the tip just as close. Now: at the wheel, one wheel radius ahead of it.
    p = RecoveryParams()
    at = Pose.from_xyz_rpy(10.0, 10.0, 0.75, 0.0, 0.0, math.pi / 2)  # heading +y
    k = keep_out_at_wheel(SPEC, p, at, 1, 0.1, 0.0, 1.75, "hub_snag")  # limb 2: front right
    fx, fy = SPEC.footprint_m[1]
    # R's x is G's +y, R's y is G's -x.
    assert k.x == pytest.approx(10.0 - fy)
    assert k.y == pytest.approx(10.0 + fx + SPEC.wheel_radius_m)
    assert k.radius_m == pytest.approx(SPEC.wheel_radius_m + SPEC.hub_length_m + p.berth_m)
    assert k.kind == "hub_snag" and k.z_top_m == 1.75
    # Reversing: the wheel met the obstacle behind it.
    kb = keep_out_at_wheel(SPEC, p, at, 2, -0.1, 0.0, 1.75, "overhang_stuck")
    assert kb.y == pytest.approx(10.0 + SPEC.footprint_m[2][0] - SPEC.wheel_radius_m)
    # Turning on the spot (counter-clockwise): the front-left wheel moves towards -x_R.
    kt = keep_out_at_wheel(SPEC, p, Pose.from_xyz_rpy(0, 0, 0.75, 0, 0, 0), 0, 0.0, 0.15,
                           1.75, "hub_snag")
    fp0 = np.array(SPEC.footprint_m[0])
    tang = np.array([-fp0[1], fp0[0]]) / np.linalg.norm(fp0)
    assert [kt.x, kt.y] == pytest.approx((fp0 + SPEC.wheel_radius_m * tang).tolist())


def test_a_repeat_snag_at_one_spot_gets_a_wider_keep_out() -> None:
    p = RecoveryParams()
    at = Pose.from_xyz_rpy(10.0, 10.0, 0.75, 0.0, 0.0, 0.0)
    k1 = keep_out_at_wheel(SPEC, p, at, 0, 0.1, 0.0, 1.75, "hub_snag")
    at2 = Pose.from_xyz_rpy(10.3, 10.4, 0.75, 0.0, 0.0, 0.3)
    k2 = keep_out_at_wheel(SPEC, p, at2, 0, 0.1, 0.0, 1.75, "hub_snag", [k1])
    assert k2.radius_m == pytest.approx(p.repeat_growth * k1.radius_m)
    k3 = keep_out_at_wheel(SPEC, p, at2, 0, 0.1, 0.0, 1.75, "hub_snag", [k1, k2])
    assert k3.radius_m == pytest.approx(p.max_keep_out_radius_m)
    far = keep_out_at_wheel(SPEC, p, Pose.from_xyz_rpy(20.0, 10.0, 0.75, 0, 0, 0), 0, 0.1,
                            0.0, 1.75, "hub_snag", [k1, k2])
    assert far.radius_m == pytest.approx(k1.radius_m)


def test_a_back_off_that_times_out_part_way_still_counts() -> None:
    # Old code: any timeout ended the trial ("could not back away"), even 0.9 m clear.
    p = RecoveryParams(backoff_timeout_s=5.0)
    start = Pose.from_xyz_rpy(0.0, 0.0, 0.75, 0.0, 0.0, 0.0)
    track = np.column_stack([np.linspace(-3.0, 0.0, 31), np.zeros(31)])
    ba = BackAway(track, start, 0.0, p, 0.15, distance_m=1.2)
    assert ba.timeout_s == pytest.approx(2.0 * 1.2 / p.backoff_speed_mps)
    t_end = ba.timeout_s + 0.1
    assert ba.update(Pose.from_xyz_rpy(-0.3, 0.0, 0.75, 0, 0, 0), t_end)[2] == "done"
    ba2 = BackAway(track, start, 0.0, p, 0.15, distance_m=1.2)
    assert ba2.update(Pose.from_xyz_rpy(-0.1, 0.0, 0.75, 0, 0, 0), t_end)[2] == "failed"


def test_a_wedged_back_off_ends_when_it_stops_gaining_ground() -> None:
    # Old code: a wedged rover reversed until the timeout (a hip motor overheated first).
    p = RecoveryParams()
    start = Pose.from_xyz_rpy(0.0, 0.0, 0.75, 0.0, 0.0, 0.0)
    track = np.column_stack([np.linspace(-3.0, 0.0, 31), np.zeros(31)])
    ba = BackAway(track, start, 0.0, p, 0.15, distance_m=1.2)
    stuck = Pose.from_xyz_rpy(-0.35, 0.0, 0.75, 0, 0, 0)
    assert ba.update(stuck, 1.0)[2] == "backing"
    assert ba.update(stuck, 1.0 + p.backoff_stall_s - 0.5)[2] == "backing"
    assert ba.update(stuck, 1.0 + p.backoff_stall_s + 0.1)[2] == "done"
    assert 1.0 + p.backoff_stall_s + 0.1 < ba.timeout_s


def _rover_area_points(pose: Pose) -> np.ndarray:
    """A 61 x 61 grid over the area clear_of_rover keeps free: footprint + wheel (+ hub)."""
    fp = SPEC.footprint_array
    ax = np.max(np.abs(fp[:, 0])) + SPEC.wheel_radius_m
    ay = np.max(np.abs(fp[:, 1])) + SPEC.wheel_radius_m + SPEC.hub_length_m
    gx, gy = np.meshgrid(np.linspace(-ax, ax, 61), np.linspace(-ay, ay, 61))
    c, s_ = math.cos(pose.yaw), math.sin(pose.yaw)
    return np.column_stack([pose.x + c * gx.ravel() - s_ * gy.ravel(),
                            pose.y + s_ * gx.ravel() + c * gy.ravel()])


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), r=st.floats(0.2, 0.9), yaw=st.floats(-math.pi, math.pi))
def test_a_keep_out_never_swallows_the_rover_it_was_placed_for(x, y, r, yaw) -> None:
    pose = Pose.from_xyz_rpy(0.3, -0.2, 0.75, 0.0, 0.0, yaw)
    k = KeepOut(x, y, r, 1.0, "hub_snag")
    out = clear_of_rover(SPEC, k, pose, margin_m=0.1, min_radius_m=0.1)
    gap = float(np.min(np.hypot(*(_rover_area_points(pose) - [x, y]).T)))
    step = 0.03  # grid spacing is about 2.5 cm
    if out is None:  # dropped: even a 0.1 m pillar would come within 10 cm of the rover
        assert gap <= 0.1 + 0.1 + step
        return
    assert (out.x, out.y, out.z_top_m, out.kind) == (k.x, k.y, k.z_top_m, k.kind)
    assert 0.1 - 1e-9 <= out.radius_m <= r + 1e-12
    assert gap >= out.radius_m + 0.1 - step  # the pillar stays 10 cm off the rover
    if out.radius_m < r:
        assert gap <= r + 0.1 + step  # only shrunk when it would come nearer than that


def test_a_far_keep_out_is_left_as_it_is_a_near_one_shrinks_and_one_underneath_goes() -> None:
    pose = Pose.from_xyz_rpy(0.0, 0.0, 0.75, 0.0, 0.0, 0.0)
    far = KeepOut(5.0, 0.0, 0.9, 1.0, "hub_snag")
    assert clear_of_rover(SPEC, far, pose, 0.1, 0.1) is far
    ax = float(np.max(np.abs(SPEC.footprint_array[:, 0]))) + SPEC.wheel_radius_m
    near = KeepOut(ax + 0.5, 0.0, 0.9, 1.0, "hub_snag")  # 0.5 m ahead of the front wheels
    shrunk = clear_of_rover(SPEC, near, pose, 0.1, 0.1)
    assert shrunk is not None and shrunk.radius_m == pytest.approx(0.4)
    assert clear_of_rover(SPEC, KeepOut(0.0, 0.0, 0.9, 1.0, "hub_snag"), pose, 0.1, 0.1) is None
