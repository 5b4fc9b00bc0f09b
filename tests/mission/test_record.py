"""MissionRecord: the running distance equals the summed truth track."""

from __future__ import annotations

import numpy as np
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
