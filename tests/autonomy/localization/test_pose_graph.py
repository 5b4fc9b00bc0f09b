import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.localization import PoseGraph


def _t(x: float, y: float = 0.0) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, 0.0)
    return t


def test_priors_pull_a_biased_odometry_chain_onto_the_truth() -> None:
    g = PoseGraph()
    # Truth: 1 m steps along x. Odometry reads 1.05 m per step (5 % scale error).
    g.add_keyframe(_t(0.0), None, 1e-3, 1e-3)
    for k in range(1, 11):
        g.add_keyframe(_t(1.05 * k), _t(1.05), 0.01, 0.05)
    g.optimize()
    assert g.pose(10)[0, 3] == pytest.approx(10.5, abs=1e-6)
    g.add_prior(10, _t(10.0), 1e-3, 1e-3)
    g.optimize()
    xs = np.array([p[0, 3] for p in g.poses()])
    assert xs[10] == pytest.approx(10.0, abs=0.01)
    # The error is spread along the chain: the middle moves by about half.
    assert xs[5] == pytest.approx(5.0, abs=0.05)
    assert g.n_priors == 1 and g.n_keyframes == 11


def test_loop_closure_removes_drift_around_a_square() -> None:
    g = PoseGraph()
    g.add_keyframe(np.eye(4), None, 1e-4, 1e-4)
    # Drive a 4 m square with 1 m steps; odometry under-turns by 1 deg per corner.
    step = _t(1.0)
    turn = np.eye(4)
    a = np.radians(89.0)
    turn[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    pose = np.eye(4)
    for k in range(1, 17):
        rel = step @ turn if k % 4 == 0 else step
        pose = pose @ rel
        g.add_keyframe(pose, rel, 0.01, 0.01)
    g.optimize()
    before = np.linalg.norm(g.pose(16)[:3, 3])
    g.add_loop(0, 16, np.eye(4), 1e-3, 1e-3)
    g.optimize()
    after = np.linalg.norm(g.pose(16)[:3, 3])
    assert before > 0.1
    assert after < 0.02
    assert g.n_loops == 1


def test_bad_keys() -> None:
    g = PoseGraph()
    g.add_keyframe(np.eye(4), None, 1e-3, 1e-3)
    with pytest.raises(InvalidInput, match="key 3"):
        g.pose(3)
    with pytest.raises(InvalidInput, match="odometry edge"):
        g.add_keyframe(np.eye(4), None, 1e-3, 1e-3)
    with pytest.raises(InvalidInput):
        g.add_prior(-1, np.eye(4), 1e-3, 1e-3)


def test_localization_loads_next_to_the_planner() -> None:
    # gtsam segfaulted when imported after ompl; the pose graph is open3d's for that reason.
    import subprocess
    import sys

    code = ("import ompl.base, ompl.geometric\n"
            "import server.autonomy.localization.slam as s\n"
            "g = s.PoseGraph(); g.add_keyframe(__import__('numpy').eye(4), None, 0.01, 0.01)\n"
            "g.optimize(); print('ok', flush=True)\n"
            "import os; os._exit(0)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=False, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-500:]
