import math

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.tracker import (
    PathTracker,
    TrackerParams,
    TrackerState,
    select_waypoints,
)
from server.autonomy.transforms import Pose


def make_path(xy: list[tuple[float, float]], modes: list[Mode] | None = None) -> PlannedPath:
    poses = []
    for i, (x, y) in enumerate(xy):
        contacts = np.array([[x + 0.55, y + 0.45, 0], [x + 0.55, y - 0.45, 0],
                             [x - 0.55, y - 0.45, 0], [x - 0.55, y + 0.45, 0.2]], float)
        mode = modes[i] if modes else Mode.PASSIVE
        poses.append(PathPose(Pose(x, y, 0.75), mode, 0.6 + 0.01 * i, 0.9, contacts))
    return PlannedPath(poses, "exact", "test", 0.0, 0.0, 0.1, 0.1)


def simulate(tracker: PathTracker, x: float, y: float, yaw: float, dt: float = 0.1,
             t_max: float = 600.0, disturb=None):
    """Kinematic unicycle driven by the tracker; returns the trace and states seen."""
    trace, states, t = [(x, y, yaw)], [], 0.0
    while t < t_max:
        cmd = tracker.update(Pose.from_xyz_rpy(x, y, 0.75, 0.0, 0.0, yaw))
        states.append(cmd.state)
        if cmd.done:
            break
        yaw += cmd.wz_rad_s * dt
        x += cmd.vx_mps * math.cos(yaw) * dt
        y += cmd.vx_mps * math.sin(yaw) * dt
        if disturb is not None:
            x, y, yaw = disturb(t, x, y, yaw)
        trace.append((x, y, yaw))
        t += dt
    return np.array(trace), states, t


def test_straight_path_drives_to_the_end() -> None:
    tr = PathTracker(DEFAULT_SPEC)
    tr.set_path(make_path([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]))
    trace, states, t = simulate(tr, 0.0, 0.0, 0.0)
    assert states[-1] is TrackerState.DONE
    assert np.hypot(trace[-1, 0] - 3.0, trace[-1, 1]) <= 0.15 + 1e-9
    # Already aligned: no steering at all, and 3 m at 0.1 m/s takes ~28.5 s.
    assert TrackerState.STEER not in states[1:]
    assert 27.0 <= t <= 30.0
    assert np.abs(trace[:, 2]).max() < 1e-9


def test_turn_on_the_spot_then_drive() -> None:
    tr = PathTracker(DEFAULT_SPEC)
    tr.set_path(make_path([(0.0, 0.0), (0.0, 2.0)]))
    trace, states, _ = simulate(tr, 0.0, 0.0, 0.0)
    first_drive = states.index(TrackerState.DRIVE)
    assert all(s is TrackerState.STEER for s in states[:first_drive])
    # While steering the rover stays put and turns to face +y within the steer tolerance.
    assert np.allclose(trace[:first_drive + 1, :2], 0.0)
    assert abs(trace[first_drive, 2] - math.pi / 2) <= math.radians(4.0) + 1e-9
    assert states[-1] is TrackerState.DONE
    assert np.hypot(trace[-1, 0], trace[-1, 1] - 2.0) <= 0.15 + 1e-9


def test_l_shaped_path_visits_corner() -> None:
    tr = PathTracker(DEFAULT_SPEC, TrackerParams(waypoint_tolerance_m=0.1))
    tr.set_path(make_path([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]))
    trace, states, _ = simulate(tr, 0.0, 0.0, 0.0)
    assert states[-1] is TrackerState.DONE
    assert np.hypot(trace[:, 0] - 2.0, trace[:, 1]).min() <= 0.1 + 1e-6
    # Exactly one turn on the spot of ~90 deg at the corner.
    dyaw = np.abs(np.diff(trace[:, 2])).sum()
    assert math.radians(80) <= dyaw <= math.radians(100)


def test_yaw_error_threshold_sends_back_to_steer() -> None:
    tr = PathTracker(DEFAULT_SPEC, TrackerParams(heading_gain_per_s=0.0))
    tr.set_path(make_path([(0.0, 0.0), (5.0, 0.0)]))

    def kick(t, x, y, yaw):  # a slip yaws the rover 40 deg at t = 10 s
        return x, y, yaw + (math.radians(40.0) if abs(t - 10.0) < 1e-6 else 0.0)

    trace, states, _ = simulate(tr, 0.0, 0.0, 0.0, disturb=kick)
    i = states.index(TrackerState.STEER, 1)
    assert states[i - 1] is TrackerState.DRIVE
    assert states[-1] is TrackerState.DONE
    assert abs(trace[-1, 0] - 5.0) <= 0.15


def test_small_yaw_error_below_threshold_keeps_driving() -> None:
    # Heading feedback while driving corrects a 10 deg slip without a turn on the spot.
    tr = PathTracker(DEFAULT_SPEC, TrackerParams(yaw_error_threshold_rad=math.radians(30)))
    tr.set_path(make_path([(0.0, 0.0), (5.0, 0.0)]))

    def kick(t, x, y, yaw):
        return x, y, yaw + (math.radians(10.0) if abs(t - 10.0) < 1e-6 else 0.0)

    _, states, _ = simulate(tr, 0.0, 0.0, 0.0, disturb=kick)
    assert TrackerState.STEER not in states[1:]


def test_mode_and_body_window_follow_the_segment() -> None:
    modes = [Mode.PASSIVE, Mode.PASSIVE, Mode.ACTIVE, Mode.PASSIVE]
    tr = PathTracker(DEFAULT_SPEC, TrackerParams(min_waypoint_spacing_m=0.5))
    tr.set_path(make_path([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)], modes))
    cmd = tr.update(Pose(0.1, 0.0, 0.75))
    assert cmd.mode is Mode.PASSIVE and cmd.waypoint_index == 1
    # Relative to the mean planned contact z (0.05 m here): R height above the wheels.
    assert cmd.body_z_window == pytest.approx((0.55, 0.85))
    cmd = tr.update(Pose(1.5, 0.0, 0.75))  # passed waypoint 1: segment 1 -> 2 is active
    assert cmd.waypoint_index == 2 and cmd.mode is Mode.ACTIVE
    cmd = tr.update(Pose(2.6, 0.0, 0.75))
    assert cmd.waypoint_index == 3 and cmd.mode is Mode.ACTIVE  # segment touches pose 2
    assert cmd.nearest_index == 3 and cmd.body_z_window == pytest.approx((0.58, 0.85))


def test_select_waypoints_merges_dense_poses() -> None:
    xy = np.array([[0.0, 0.0], [0.1, 0.0], [0.35, 0.0], [0.4, 0.0], [0.7, 0.0], [0.75, 0.0]])
    assert select_waypoints(xy, 0.3) == [2, 5]
    assert select_waypoints(xy[:1], 0.3) == [0]


def test_bad_parameters_and_paths() -> None:
    with pytest.raises(InvalidInput, match="waypoint_tolerance_m"):
        PathTracker(DEFAULT_SPEC, TrackerParams(waypoint_tolerance_m=0.0))
    with pytest.raises(InvalidInput, match="steer_tolerance_rad"):
        PathTracker(DEFAULT_SPEC, TrackerParams(steer_tolerance_rad=0.5,
                                                yaw_error_threshold_rad=0.3))
    tr = PathTracker(DEFAULT_SPEC)
    with pytest.raises(InvalidInput, match="empty path"):
        tr.set_path(PlannedPath([], "failed", "test", 0.0, 0.0, None, 0.0))
    assert tr.update(Pose(0, 0, 0)).done
