"""MissionRecord: the running distance equals the summed truth track."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.rover_io import GroundTruth
from server.autonomy.transforms import Pose
from server.mission.record import MissionRecord


@settings(max_examples=25, deadline=None)
@given(steps=st.lists(st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.05, 0.05)),
                      min_size=0, max_size=60))
def test_running_distance_equals_the_sum_of_track_steps(steps: list[tuple[float, float, float]]) -> None:
    rec = MissionRecord()
    xyz = np.cumsum(np.array([(0.0, 0.0, 0.7), *steps]), axis=0)
    for k, p in enumerate(xyz):
        truth = GroundTruth(0.05 * k, Pose(*(float(v) for v in p)), np.zeros((4, 3)), np.ones(4, bool))
        rec.add(truth, truth.world_from_rover, "stop", [], -1)
        want = float(np.linalg.norm(np.diff(xyz[:k + 1], axis=0), axis=1).sum()) if k else 0.0
        assert abs(rec.distance_m() - want) < 1e-9


def test_a_long_record_costs_the_bytes_of_its_numbers() -> None:
    import tracemalloc

    rng = np.random.default_rng(0)
    poses = [Pose(*rng.normal(size=3), *(q / np.linalg.norm(q)))
             for q in rng.normal(size=(20_000, 4))]
    tracemalloc.start()
    rec = MissionRecord()
    base = tracemalloc.get_traced_memory()[0]
    for k, p in enumerate(poses):
        truth = GroundTruth(0.05 * k, p, np.full((4, 3), k, float), np.ones(4, bool))
        rec.add(truth, p, "stop", [], -1)
    grown = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    # 26 numbers a tick (208 B), capacity doubled at most once past the rows: < 450 B a tick.
    assert grown < 20_000 * 450, grown
    assert len(rec) == 20_000 and rec.contacts.shape == (20_000, 4, 3)
    assert rec.track[123] == poses[123] and rec.contacts[7, 2, 1] == 7.0
    assert np.isnan(rec.planned_wheel4_z).all() and (rec.plan_index == -1).all()


def _pose_track(xs: list[float], y: float = 0.0) -> list[GroundTruth]:
    return [GroundTruth(0.05 * k, Pose(x, y, 0.7), np.array([[x, y + dy, 0.0] for dy in
                                                               (-0.5, 0.5, -0.5, 0.5)]),
                        np.ones(4, bool)) for k, x in enumerate(xs)]


def _plan(xs: list[float]):
    from server.autonomy.path import PathPose, PlannedPath
    from server.autonomy.settle_types import Mode

    poses = [PathPose(Pose(x, 0.0, 0.7), Mode.ACTIVE, 0.5, 0.9,
                      np.array([[x, dy, 0.0] for dy in (-0.5, 0.5, -0.5, 0.5)])) for x in xs]
    return PlannedPath(poses, "exact", "abitstar", 1.0, 1.0, 0.1, 0.1)


def test_the_traverse_rmse_counts_the_ticks_off_the_plan_the_tracking_rmse_leaves_out() -> None:
    plans = [_plan([0.0, 1.0, 2.0])]
    rec = MissionRecord()
    for t in _pose_track([0.0, 0.5, 1.0]):  # on the plan, tracking
        rec.add(t, t.world_from_rover, "drive", plans, 0)
    for t in _pose_track([1.0, 1.0], y=0.3):  # shoved 0.3 m sideways, recovering
        rec.add(t, t.world_from_rover, "recover", plans, 0)
    assert rec.contact_rmse(plans) == 0.0  # tracking-only: blind to the 0.3 m
    # 2 of 5 ticks 0.3 m off, all four wheels: sqrt(2 * 0.09 / 5)
    assert rec.contact_rmse(plans, traverse=True) == pytest.approx(np.sqrt(2 * 0.09 / 5))


def test_completion_is_judged_on_the_true_pose() -> None:
    from server.mission.record import GOAL_MISSED, truth_verdict

    rec = MissionRecord()
    for t in _pose_track([0.0, 1.0, 2.0, 3.0]):
        est = Pose(t.world_from_rover.x + 0.5, 0.0, 0.7)  # the estimate runs 0.5 m ahead
        rec.add(t, est, "drive", [], -1)
    arrival = rec.goal_check([(1.0, 0.0), (3.45, 0.0)], 0.35, reached=2)
    assert arrival["goal_errors_truth_m"] == pytest.approx([0.0, 0.45])
    assert arrival["reached_by_truth"] == 1 and arrival["estimate_error_at_goal_m"] == 0.5
    status, failures, cls, msg = truth_verdict("completed", arrival, 2, 0, None, "")
    assert (status, failures, cls) == ("failed", 1, GOAL_MISSED)
    assert "goal 2 of 2" in msg and "0.45 m" in msg and arrival["completed_by_estimate"]
    ok = rec.goal_check([(1.0, 0.0), (3.2, 0.0)], 0.35, reached=2)
    assert truth_verdict("completed", ok, 2, 0, None, "") == ("completed", 0, None, "")
    failed = rec.goal_check([(1.0, 0.0), (9.0, 0.0)], 0.35, reached=1)
    assert truth_verdict("failed", failed, 2, 1, "hub_snag", "snag") == (
        "failed", 1, "hub_snag", "snag")
    assert not failed["completed_by_estimate"]


def test_a_lift_is_not_driven_distance_or_turning() -> None:
    from server.autonomy.rover_spec import DEFAULT_SPEC

    rec = MissionRecord()
    for t in _pose_track([0.0, 0.5, 1.0]):
        rec.add(t, t.world_from_rover, "drive", [], -1)
    rec.break_track()  # the operator lifts the rover 3 m ahead and turns it
    for k, x in enumerate([4.0, 4.5]):
        g = GroundTruth(1.0 + 0.05 * k, Pose.from_xyz_rpy(x, 0.0, 0.7, 0.0, 0.0, 1.0),
                        np.zeros((4, 3)), np.ones(4, bool))
        rec.add(g, g.world_from_rover, "drive", [], -1)
    assert rec.distance_m() == pytest.approx(1.5)
    m = rec.metrics(DEFAULT_SPEC, [], 3000.0, 1, 0, 1, 0.0, True)
    assert m.distance_m == pytest.approx(1.5) and m.rot_distance_m == pytest.approx(0.0)
    assert m.energy_kj_per_m == pytest.approx(2.0) and m.disengagement_rate_per_10m == pytest.approx(10 / 1.5)


def test_the_record_keeps_energy_and_mode_per_tick_for_the_energy_learner() -> None:
    from server.autonomy.path import Mode

    rec = MissionRecord()
    for k, (e, mode) in enumerate([(0.0, Mode.PASSIVE), (1.5, "active"), (4.0, Mode.ACTIVE)]):
        truth = GroundTruth(0.05 * k, Pose(0.1 * k, 0.0, 0.7), np.zeros((4, 3)), np.ones(4, bool))
        rec.add(truth, truth.world_from_rover, "drive", [], -1, energy_j=e, mode=mode)
    assert rec.energy_j.tolist() == [0.0, 1.5, 4.0]
    assert rec.mode.tolist() == [0, 1, 1]
    trace = rec.trace()
    assert trace["mode"].tolist() == [0, 1, 1] and trace["energy_j"][-1] == 4.0
    with pytest.raises(ValueError):
        rec.add(truth, truth.world_from_rover, "drive", [], -1, energy_j=5.0, mode="walking")
