import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.localization import ScanOdometry, SlamConfig, scan_to_rover
from server.autonomy.localization.motion_prior import MotionPrior
from server.autonomy.localization.odometry import gyro_rotation
from server.autonomy.localization.se3 import inverse, rotation_angle
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.sim.kinematic_drive import s_curve_path

MOUNT = DEFAULT_SPEC.lidar.mount_in_rover_m


def test_odometry_drift_is_small_on_rough_terrain(terrain) -> None:
    cfg = SlamConfig()
    odo = None
    prior = MotionPrior(DEFAULT_SPEC)
    path = s_curve_path((4.0, 8.0), 0.0, 8.0, amplitude_m=1.0)
    keyframes = 0
    for s in terrain.drive.drive(path, speed_mps=0.2, max_seconds=9.0):
        pts = scan_to_rover(s.frame.lidar.points_sensor, MOUNT, cfg.min_range_m, cfg.max_range_m)
        if odo is None:
            odo = ScanOdometry(cfg, s.world_from_rover)
            prior.add(s.frame, 0.0)
            step = odo.update(pts)
            start = s.world_from_rover
        else:
            prior.add(s.frame, 0.1)
            step = odo.update(pts, prior.prev_from_cur, prior.covariance())
        prior.reset()
        assert step.ok, f"odometry failed at {s.distance_m:.2f} m (fitness {step.fitness:.2f})"
        keyframes += step.keyframe
    dist = s.distance_m
    err = np.linalg.norm(step.odom_from_rover[:3, 3] - s.world_from_rover[:3, 3])
    rot_err = rotation_angle(inverse(step.odom_from_rover)[:3, :3] @ s.world_from_rover[:3, :3])
    print(f"odometry: {dist:.2f} m, end error {err:.3f} m ({100 * err / dist:.2f} %), "
          f"{np.degrees(rot_err):.2f} deg, {keyframes} keyframes")
    assert dist > 1.7
    assert err < 0.01 * dist
    assert rot_err < np.radians(1.0)
    # Keyframes at least every keyframe_distance_m (0.5 m), more where the S-curve turns
    # past keyframe_angle_rad, but far fewer than scans.
    assert dist / cfg.keyframe_distance_m - 1 <= keyframes <= 3 * dist / cfg.keyframe_distance_m
    assert np.linalg.norm(start[:3, 3] - s.world_from_rover[:3, 3]) > 1.5


def test_scan_to_rover_crops_and_shifts() -> None:
    p = np.array([[0.5, 0, 0], [5.0, 0, 0], [50.0, 0, 0], [np.nan, 0, 0]])
    out = scan_to_rover(p, MOUNT, 1.0, 30.0)
    assert out.shape == (1, 3)
    assert np.allclose(out[0], [5.3, 0.0, 0.35])
    with pytest.raises(InvalidInput, match="N, 3"):
        scan_to_rover(np.zeros((4, 2)), MOUNT, 1.0, 30.0)


def test_empty_first_scan_is_rejected() -> None:
    with pytest.raises(InvalidInput, match="usable points"):
        ScanOdometry(SlamConfig()).update(np.zeros((10, 3)) + 5.0, None)


def test_gyro_rotation_matches_rate() -> None:
    r = gyro_rotation(np.array([0.0, 0.0, 0.5]), 0.2)
    assert rotation_angle(r) == pytest.approx(0.1)
    assert np.arctan2(r[1, 0], r[0, 0]) == pytest.approx(0.1)


def test_lidar_alone_with_constant_velocity_on_rough_terrain(terrain) -> None:
    # No wheel encoders: gyro rotation + constant velocity; the rough terrain constrains
    # every direction, so LiDAR carries the translation.
    cfg = SlamConfig()
    odo = None
    path = s_curve_path((4.0, 8.0), 0.0, 8.0, amplitude_m=1.0)
    for s in terrain.drive.drive(path, speed_mps=0.2, max_seconds=8.0):
        pts = scan_to_rover(s.frame.lidar.points_sensor, MOUNT, cfg.min_range_m, cfg.max_range_m)
        if odo is None:
            odo = ScanOdometry(cfg, s.world_from_rover)
            step = odo.update(pts)
            continue
        rot = np.eye(4)
        rot[:3, :3] = gyro_rotation(s.frame.gyro_rad_s, 0.1)
        step = odo.update(pts, rot, translation_known=False)
        assert step.ok
    err = np.linalg.norm(step.odom_from_rover[:3, 3] - s.world_from_rover[:3, 3])
    print(f"lidar-only odometry: {s.distance_m:.2f} m, end error {err:.3f} m")
    assert err < 0.03 * s.distance_m


def test_wheel_inertial_prior_follows_the_drive(terrain) -> None:
    prior = MotionPrior(DEFAULT_SPEC)
    est = None
    path = s_curve_path((4.0, 8.0), 0.3, 6.0, amplitude_m=1.0)
    for s in terrain.drive.drive(path, speed_mps=0.2, max_seconds=15.0):
        if est is None:
            est = s.world_from_rover.copy()
            prior.add(s.frame, 0.0)
        else:
            prior.add(s.frame, 0.1)
            est = est @ prior.prev_from_cur
        prior.reset()
    err = np.linalg.norm(est[:2, 3] - s.world_from_rover[:2, 3])
    assert s.distance_m > 2.5
    assert err < 0.01 * s.distance_m
    assert np.all(np.diag(prior.covariance()) > 0)
