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


def _drive(g: PoseGraph, n: int, rng: np.random.Generator) -> np.ndarray:
    """A circle of 0.5 m odometry steps with noise, a global prior every 3rd keyframe and a
    loop closure every 50th; returns the true positions."""
    truth, est = np.eye(4), np.eye(4)
    hist = []
    for k in range(n):
        rel = np.eye(4)
        rel[0, 3], a = 0.5, 0.05
        rel[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        truth = truth @ rel
        noisy = rel.copy()
        noisy[:3, 3] += rng.normal(0.0, 0.01, 3)
        est = est @ noisy
        g.add_keyframe(truth if k == 0 else est, None if k == 0 else noisy, 0.001, 0.01)
        if k % 3 == 0 and k > 0:
            prior = truth.copy()
            prior[:3, 3] += rng.normal(0.0, 0.005, 3)
            g.add_prior(k, prior, 0.002, 0.005)
        if k % 50 == 49:
            g.add_loop(k - 30, k, np.linalg.inv(hist[k - 30]) @ truth, 0.002, 0.02)
        hist.append(truth.copy())
        g.optimize()
    return np.array([t[:3, 3] for t in hist])


def test_a_window_as_long_as_the_drive_is_the_full_graph() -> None:
    full, win = PoseGraph(window=10_000), PoseGraph(window=40)
    _drive(full, 40, np.random.default_rng(1))
    _drive(win, 40, np.random.default_rng(1))
    a = np.array([p[:3, 3] for p in full.poses()])
    b = np.array([p[:3, 3] for p in win.poses()])
    assert np.abs(a - b).max() < 1e-9


def test_the_window_bounds_the_graph_and_keeps_the_estimate() -> None:
    full, win = PoseGraph(window=10_000), PoseGraph(window=40)
    truth = _drive(full, 200, np.random.default_rng(2))
    _drive(win, 200, np.random.default_rng(2))
    a = np.array([p[:3, 3] for p in full.poses()])
    b = np.array([p[:3, 3] for p in win.poses()])
    # Only edges touching the newest 40 keyframes are kept (odometry, priors, loops).
    assert len(win._edges) < 2 * 40
    assert len(full._edges) > 250
    assert win.first_active == 160 and win.n_keyframes == 200
    assert np.abs(a - b).max() < 1e-3
    assert np.abs(b - truth).max() < 0.05
    assert np.allclose(win.positions(), b)


def test_a_window_needs_two_keyframes() -> None:
    with pytest.raises(InvalidInput, match="at least 2"):
        PoseGraph(window=1)
