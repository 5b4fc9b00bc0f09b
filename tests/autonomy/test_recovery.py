import math

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.recovery import (
    BackAway,
    KeepOut,
    RecoveryParams,
    apply_keep_outs,
    reverse_track,
)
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


def test_the_default_back_off_leaves_room_to_turn_clear_of_the_keep_out() -> None:
    # After backing off (done at 90 % of backoff_m), the pillar's near edge must lie beyond
    # the circle the wheels sweep in a turn on the spot, or the replan cannot start.
    from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC

    p = RecoveryParams()
    sweep = float(np.max(np.linalg.norm(SPEC.footprint_array, axis=1))) + SPEC.wheel_radius_m
    edge = 0.9 * p.backoff_m + p.keep_out_ahead_m - p.keep_out_radius_m
    assert edge >= sweep + 0.1, (edge, sweep)
