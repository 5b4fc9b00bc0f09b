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
