import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.localization import GlobalRegistrar, SlamConfig, scan_to_rover
from server.autonomy.localization.se3 import inverse, rotation_angle
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import rpy_to_matrix

CFG = SlamConfig()


def _scan(terrain, x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    pose = terrain.drive.pose_at(x, y, yaw)
    scan = terrain.drive.lidar.scan(pose, 0.0)
    pts = scan_to_rover(scan.points_sensor, DEFAULT_SPEC.lidar.mount_in_rover_m,
                        CFG.min_range_m, CFG.max_range_m)
    return pose, pts


def _offset(pose: np.ndarray, dist_m: float, bearing: float, yaw_rad: float) -> np.ndarray:
    g = pose.copy()
    g[:2, 3] += dist_m * np.array([np.cos(bearing), np.sin(bearing)])
    g[:3, :3] = rpy_to_matrix(0.0, 0.0, yaw_rad) @ pose[:3, :3]
    return g


@pytest.fixture(scope="module")
def registrar(terrain) -> GlobalRegistrar:
    return GlobalRegistrar(terrain.global_map.surface_points, CFG)


@pytest.mark.parametrize("x, y, yaw, bearing, sign", [(6.0, 7.0, 0.3, 0.8, 1), (10.0, 9.0, -2.0, 3.5, -1)])
def test_relocalizes_from_1m_10deg(terrain, registrar, x, y, yaw, bearing, sign) -> None:
    pose, pts = _scan(terrain, x, y, yaw)
    fix = registrar.relocalize(pts, _offset(pose, 1.0, bearing, sign * np.radians(10.0)))
    err = inverse(pose) @ fix.world_from_rover
    assert fix.accepted, fix.reason
    assert np.linalg.norm(err[:3, 3]) < 0.05
    assert rotation_angle(err[:3, :3]) < np.radians(1.0)
    assert fix.registration.fitness > 0.9 and fix.registration.inlier_rmse_m < 0.03


def test_reports_failure_from_5m_90deg(terrain, registrar) -> None:
    for x, y, yaw, bearing in [(6.0, 7.0, 0.3, 2.0), (9.0, 9.0, 1.5, -1.0)]:
        pose, pts = _scan(terrain, x, y, yaw)
        fix = registrar.relocalize(pts, _offset(pose, 5.0, bearing, np.radians(90.0)))
        err = np.linalg.norm(fix.world_from_rover[:3, 3] - pose[:3, 3])
        # Either it is rejected, or (never wrongly) accepted at the true pose.
        assert not fix.accepted or err < 0.05, f"accepted a wrong pose {err:.2f} m off"
        assert not fix.accepted, "a 5 m / 90 deg guess lies outside the search region"
        assert fix.reason != "ok"


def test_tracking_refines_a_good_guess(terrain, registrar) -> None:
    pose, pts = _scan(terrain, 8.0, 8.0, 0.7)
    fix = registrar.track(pts, _offset(pose, 0.15, 1.0, np.radians(2.0)))
    assert fix.accepted, fix.reason
    assert np.linalg.norm(fix.world_from_rover[:3, 3] - pose[:3, 3]) < 0.02
    assert not fix.registration.degenerate


def test_flat_ground_is_degenerate_and_rejected(flat) -> None:
    reg = GlobalRegistrar(flat.global_map.surface_points, CFG)
    pose, pts = _scan(flat, 8.0, 8.0, 0.0)
    fix = reg.track(pts, _offset(pose, 0.2, 0.0, 0.0))
    assert fix.registration.degenerate
    assert not fix.accepted and "degenerate" in fix.reason


def test_bad_inputs(registrar) -> None:
    with pytest.raises(InvalidInput, match="N, 3"):
        GlobalRegistrar(np.zeros((10, 2)), CFG)
    with pytest.raises(InvalidInput, match=">= 20"):
        GlobalRegistrar(np.zeros((5, 3)), CFG)
    with pytest.raises(InvalidInput, match="4x4"):
        registrar.relocalize(np.random.default_rng(0).normal(size=(100, 3)), np.eye(3))
    with pytest.raises(InvalidInput, match="NaN"):
        registrar.track(np.full((100, 3), np.nan), np.eye(4))
