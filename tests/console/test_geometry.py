import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import Pose
from server.console import (
    MODE_COLORS,
    elevation_colors,
    height_window_segments,
    mode_segment_colors,
    plan_segments,
    rover_limbs,
)


def _plan(modes: list[str]) -> PlannedPath:
    poses = [PathPose(Pose.from_xyz_rpy(float(k), 0.5 * k, 1.0, 0, 0, 0), Mode(m), 0.8, 1.3,
                      np.zeros((4, 3))) for k, m in enumerate(modes)]
    return PlannedPath(poses, "exact", "abitstar", 0.0, 0.0, None, 0.0)


def test_plan_segments_follow_poses_and_modes() -> None:
    segs, modes = plan_segments(_plan(["passive", "active", "active", "passive"]))
    assert segs.shape == (3, 2, 3)
    assert np.allclose(segs[1], [[1, 0.5, 1], [2, 1.0, 1]])
    assert modes == ["passive", "active", "active"]
    colors = mode_segment_colors(modes)
    assert tuple(colors[0, 0]) == MODE_COLORS["passive"]
    assert tuple(colors[1, 1]) == MODE_COLORS["active"]
    assert MODE_COLORS["passive"] != MODE_COLORS["active"]


def test_unknown_mode_is_an_error() -> None:
    with pytest.raises(ValueError, match="unknown mobility mode"):
        mode_segment_colors(["walking"])


def test_height_window_bars_span_the_window() -> None:
    bars = height_window_segments(_plan(["passive"] * 9), every=4)
    assert bars.shape == (3, 2, 3)
    assert np.allclose(bars[:, 0, 2], 0.8) and np.allclose(bars[:, 1, 2], 1.3)


@settings(max_examples=50, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-3.1, 3.1))
def test_limbs_have_spec_link_lengths(roll: float, pitch: float, yaw: float) -> None:
    pose = Pose.from_xyz_rpy(5.0, 5.0, 1.0, roll, pitch, yaw)
    limbs, wheels = rover_limbs(DEFAULT_SPEC, pose)
    upper = np.linalg.norm(limbs[:, 1] - limbs[:, 0], axis=1)
    lower = np.linalg.norm(limbs[:, 2] - limbs[:, 1], axis=1)
    assert np.allclose(upper, DEFAULT_SPEC.upper_link_m, atol=1e-6)
    assert np.allclose(lower, DEFAULT_SPEC.lower_link_m, atol=1e-6)
    # Nominal stance: wheel centres sit one wheel radius above the nominal contacts.
    t = pose.matrix()
    c_r = np.column_stack([DEFAULT_SPEC.footprint_array, np.full(4, DEFAULT_SPEC.contact_z_nominal_m)])
    c_w = c_r @ t[:3, :3].T + t[:3, 3]
    assert np.allclose(np.linalg.norm(wheels - c_w, axis=1), DEFAULT_SPEC.wheel_radius_m)


def test_elevation_colors_are_monotone_in_brightness() -> None:
    z = np.linspace(0.0, 1.0, 50)
    c = elevation_colors(z).astype(int).sum(axis=1)
    assert c.shape == (50,) and np.all(np.diff(c) >= 0) and c[-1] > c[0]
