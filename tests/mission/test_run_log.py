import base64
import hashlib

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.transforms import Pose
from server.mission.run_log import RunLog, read_run_log


def _write(path, seed: int) -> None:
    plan = PlannedPath([PathPose(Pose(1.0, 2.0, 0.7), Mode.ACTIVE, 0.6, 0.9, np.zeros((4, 3)))],
                       "exact", "abitstar", 1.0, 0.0, 0.1, 0.2)
    pts = np.random.default_rng(5).uniform(-5, 5, (10_000, 3))
    with RunLog(path, max_lidar_points=100, seed=seed) as log:
        for i in range(5):
            log.pose(0.1 * i, Pose(0.1 * i, 0, 0), Pose(0.1 * i + 0.01, 0, 0))
        log.plan(0.0, plan)
        log.lidar(0.1, pts)
        log.telemetry(0.2, {"t_s": 0.2, "distance_m": 0.4, "new_plan": None})
        log.event(0.3, {"kind": "hub_snag", "t_s": 0.3, "x": 1.0, "y": 2.0})


def test_run_log_round_trip_and_determinism(tmp_path) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    _write(a, 1)
    _write(b, 1)
    assert hashlib.sha1(a.read_bytes()).digest() == hashlib.sha1(b.read_bytes()).digest()
    msgs = read_run_log(a)
    assert len(msgs["/rover/truth"]) == 5 and len(msgs["/rover/estimate"]) == 5
    assert msgs["/rover/truth"][3][0] == pytest.approx(0.3)
    assert msgs["/rover/estimate"][1][1]["pose"]["position"]["x"] == pytest.approx(0.11)
    plan = PlannedPath.from_dict(msgs["/plan/full"][0][1])
    assert plan.poses[0].mode is Mode.ACTIVE
    cloud = msgs["/lidar"][0][1]
    xyz = np.frombuffer(base64.b64decode(cloud["data"]), dtype=np.float32).reshape(-1, 3)
    assert xyz.shape == (100, 3) and cloud["point_stride"] == 12
    assert "new_plan" not in msgs["/telemetry"][0][1]
    assert msgs["/events"][0][1]["kind"] == "hub_snag"


def test_missing_log_is_reported(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="no run log"):
        read_run_log(tmp_path / "nope.mcap")
