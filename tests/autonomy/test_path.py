"""PlannedPath / PathPose JSON round trip and validation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.path import Mode, PathPose, PlannedPath, polyline_length_m
from server.autonomy.transforms import Pose


def _pose(x: float, mode: Mode) -> PathPose:
    contacts = np.array([[x + 0.55, 0.45, 0.0], [x + 0.55, -0.45, 0.2],
                         [x - 0.55, -0.45, 0.0], [x - 0.55, 0.45, 0.0]])
    return PathPose(Pose.from_xyz_rpy(x, 0.0, 0.8, 0.01, -0.02, 0.3), mode, 0.7, 0.95, contacts)


def test_round_trip_through_json_keeps_every_field() -> None:
    path = PlannedPath(
        poses=[_pose(0.0, Mode.PASSIVE), _pose(1.0, Mode.ACTIVE)],
        status="exact", planner="abitstar", cost=5.0, length_m=1.0,
        first_solution_s=0.25, plan_time_s=1.0,
        counters={"states_sampled": 10, "motions_checked": 4, "settles": 200},
        history=[(0.25, 6.0), (0.8, 5.0)],
    )
    d = json.loads(json.dumps(path.to_dict()))
    assert d["poses"][1]["mode"] == "active"
    assert set(d["poses"][0]["pose"]) == {"x", "y", "z", "qw", "qx", "qy", "qz"}
    back = PlannedPath.from_dict(d)
    assert back.status == "exact" and back.planner == "abitstar"
    assert back.counters == path.counters
    assert back.history == path.history
    assert back.modes() == [Mode.PASSIVE, Mode.ACTIVE]
    np.testing.assert_allclose(back.poses[1].contacts_world, path.poses[1].contacts_world)
    assert back.poses[0].pose.rpy() == pytest.approx((0.01, -0.02, 0.3), abs=1e-9)
    assert back.poses[1].contact_spread_m == pytest.approx(0.2)
    np.testing.assert_allclose(back.positions()[:, 0], [0.0, 1.0])


def test_failed_path_without_solution_round_trips() -> None:
    path = PlannedPath([], "failed", "rrtconnect", float("inf"), 0.0, None, 2.0)
    back = PlannedPath.from_dict(path.to_dict())
    assert back.first_solution_s is None and not back.ok and back.poses == []


def test_bad_status_and_contacts_are_rejected() -> None:
    with pytest.raises(InvalidInput, match="status"):
        PlannedPath([], "done", "abitstar", 0.0, 0.0, None, 0.0)
    with pytest.raises(InvalidInput, match=r"\(4, 3\)"):
        PathPose(Pose(0, 0, 0), Mode.PASSIVE, 0.0, 1.0, np.zeros((3, 3)))


def test_polyline_length() -> None:
    assert polyline_length_m(np.array([[0, 0, 0], [3, 4, 0], [3, 4, 2]])) == pytest.approx(7.0)
    assert polyline_length_m(np.zeros((1, 3))) == 0.0
