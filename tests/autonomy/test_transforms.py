import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.transforms import (
    Pose,
    matrix_to_quat,
    matrix_to_rpy,
    quat_to_matrix,
    rpy_to_matrix,
    wrap_angle,
)

angles = st.floats(-3.1, 3.1, allow_nan=False)
half = st.floats(-1.5, 1.5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(angles, half, angles)
def test_rpy_matrix_round_trip(roll: float, pitch: float, yaw: float) -> None:
    m = rpy_to_matrix(roll, pitch, yaw)
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(m), 1.0)
    assert np.allclose(matrix_to_rpy(m), [roll, pitch, yaw], atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(angles, half, angles)
def test_quaternion_round_trip(roll: float, pitch: float, yaw: float) -> None:
    m = rpy_to_matrix(roll, pitch, yaw)
    q = matrix_to_quat(m)
    assert np.isclose(np.linalg.norm(q), 1.0)
    assert q[0] >= 0
    assert np.allclose(quat_to_matrix(q), m, atol=1e-9)


def test_pose_dict_and_matrix() -> None:
    p = Pose.from_xyz_rpy(1.0, 2.0, 3.0, 0.1, -0.2, 2.5)
    assert Pose.from_dict(p.to_dict()) == p
    assert np.allclose(p.rpy(), (0.1, -0.2, 2.5))
    assert np.allclose(p.matrix()[:3, 3], [1, 2, 3])
    assert np.isclose(float(wrap_angle(3 * np.pi)), -np.pi)
