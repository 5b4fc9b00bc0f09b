from dataclasses import replace

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.localization import Localizer, LocalizerHealth, SlamLocalizer
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import Pose, rpy_to_matrix
from server.sim.kinematic_drive import s_curve_path


def _guess(pose: np.ndarray, dist_m: float, yaw_deg: float) -> Pose:
    g = pose.copy()
    g[:2, 3] += dist_m * np.array([np.cos(2.0), np.sin(2.0)])
    g[:3, :3] = rpy_to_matrix(0.0, 0.0, np.radians(yaw_deg)) @ pose[:3, :3]
    return Pose.from_matrix(g)


def _run(terrain, global_map, guess_m: float, guess_deg: float, seconds: float):
    path = s_curve_path((4.0, 6.0), 0.4, 8.0, amplitude_m=1.0)
    loc = None
    errs, states = [], []
    for s in terrain.drive.drive(path, speed_mps=0.2, max_seconds=seconds):
        if loc is None:
            loc = SlamLocalizer(DEFAULT_SPEC, global_map, _guess(s.world_from_rover, guess_m,
                                                                 guess_deg))
        st = loc.update(s.frame)
        states.append(st)
        errs.append(np.linalg.norm(st.world_from_rover.position - s.world_from_rover[:3, 3]))
    return loc, np.array(errs), states, s


def test_tracks_with_the_global_map_from_a_rough_guess(terrain) -> None:
    loc, errs, states, last = _run(terrain, terrain.global_map, 1.0, 10.0, 12.0)
    assert isinstance(loc, Localizer)
    ate = float(np.sqrt(np.mean(errs**2)))
    print(f"slam: {last.distance_m:.2f} m, ATE {ate:.3f} m, max {errs.max():.3f} m, "
          f"{states[-1].stats}")
    assert last.distance_m > 2.3
    assert ate < 0.05 and errs.max() < 0.1
    assert all(s.health is not LocalizerHealth.LOST for s in states)
    assert states[-1].health is LocalizerHealth.OK
    assert states[-1].fitness > 0.8 and 0.0 < states[-1].inlier_rmse_m < 0.05
    assert states[-1].stats["global_accepted"] >= states[-1].stats["keyframes"] - 1
    # Keyframe poses come out of the pose graph, close to the drive.
    assert len(loc.keyframe_poses()) == states[-1].stats["keyframes"]


def test_is_lost_rather_than_wrong_from_5m_90deg(terrain) -> None:
    _, errs, states, _ = _run(terrain, terrain.global_map, 5.0, 90.0, 1.5)
    assert all(s.health is LocalizerHealth.LOST for s in states)
    assert "relocalization failed" in states[-1].detail
    assert errs.min() > 1.0  # it reports the guess it was given, flagged LOST


def test_odometry_only_without_a_global_map(terrain) -> None:
    _, errs, states, last = _run(terrain, None, 0.0, 0.0, 12.0)
    assert states[-1].health is LocalizerHealth.OK
    assert states[-1].detail == "odometry only"
    assert errs[-1] < 0.02 * last.distance_m
    assert states[-1].fitness > 0.5 and states[-1].inlier_rmse_m < 0.05


def test_frames_without_a_sweep_and_bad_inputs(terrain) -> None:
    pose = terrain.drive.pose_at(8.0, 8.0, 0.0)
    loc = SlamLocalizer(DEFAULT_SPEC, None, Pose.from_matrix(pose))
    st = loc.update(SensorFrame(t_s=0.0))
    assert st.health is LocalizerHealth.LOST and "first LiDAR scan" in st.detail
    frame = SensorFrame(t_s=0.1, lidar=terrain.drive.lidar.scan(pose, 0.1))
    st = loc.update(frame)
    assert st.health is LocalizerHealth.OK
    assert np.allclose(st.world_from_rover.position, pose[:3, 3], atol=1e-6)
    st2 = loc.update(SensorFrame(t_s=0.15))
    assert st2.world_from_rover == st.world_from_rover and st2.t_s == pytest.approx(0.15)
    with pytest.raises(InvalidInput, match="back in time"):
        loc.update(SensorFrame(t_s=0.05))
    with pytest.raises(InvalidInput, match="Pose"):
        SlamLocalizer(DEFAULT_SPEC, None, pose)  # type: ignore[arg-type]


def test_local_map_is_a_terrain_map_of_the_keyframes(terrain) -> None:
    loc, _, states, last = _run(terrain, None, 0.0, 0.0, 6.0)
    tmap = loc.local_map()
    assert tmap is not None
    assert tmap.metadata["kind"] == "local"
    assert tmap.metadata["keyframes"] == states[-1].stats["keyframes"]
    # Its surface lies on the terrain: compare with the DEM under each surface point.
    sp = tmap.surface_points
    ij = np.clip(np.round(sp[:, :2] / 0.1).astype(int), 0, terrain.heights.shape[0] - 1)
    dz = sp[:, 2] - terrain.heights[ij[:, 0], ij[:, 1]]
    assert len(sp) > 1000
    assert float(np.median(np.abs(dz))) < 0.05
    # The rover's own surroundings are observed.
    xy = last.world_from_rover[:2, 3]
    probe = np.array([[xy[0] + 2.0, xy[1], terrain.heights[ij[0, 0], ij[0, 1]]]])
    assert tmap.contains(probe).all()
    assert loc.local_map() is tmap  # cached until a new keyframe


def test_tracks_through_wheel_slip_and_gyro_tilt_drift(terrain) -> None:
    """The PyBullet rover's failure on site 2: the wheels slip (the encoders overstate the
    travel by 30 %) and the integrated gyro drifts in roll and pitch (~0.5 deg/s, a point
    sample of a vibrating body). Global fixes must keep being accepted and the rover must
    never be reported LOST.

    Before the fix (window-merged global registration, a 0.002 rad/s tilt prior, 5 s
    keyframes) the merged keyframe clouds were smeared by the slip and every fix after
    the first few was rejected: the error grew past 0.2 m and health went LOST.
    """
    from server.sim.kinematic_drive import KinematicDrive

    drive = KinematicDrive(DEFAULT_SPEC, terrain.vertices, terrain.triangles, seed=3,
                           lidar=terrain.drive.lidar)
    path = s_curve_path((4.0, 6.0), 0.4, 8.0, amplitude_m=1.0)
    tilt_drift_rad_s = np.array([0.008, -0.008, 0.0])
    loc, wheel0 = None, None
    errs, states = [], []
    for s in drive.drive(path, speed_mps=0.1, max_seconds=25.0):
        q = s.frame.joint_positions_rad.copy()
        if wheel0 is None:
            wheel0 = q[:, 4].copy()
        q[:, 4] = wheel0 + 1.3 * (q[:, 4] - wheel0)
        frame = replace(s.frame, joint_positions_rad=q,
                        gyro_rad_s=s.frame.gyro_rad_s + tilt_drift_rad_s)
        if loc is None:
            loc = SlamLocalizer(DEFAULT_SPEC, terrain.global_map,
                                Pose.from_matrix(s.world_from_rover))
        st = loc.update(frame)
        states.append(st)
        errs.append(np.linalg.norm(st.world_from_rover.position - s.world_from_rover[:3, 3]))
    e = np.array(errs)
    stats = states[-1].stats
    print(f"slip: {s.distance_m:.2f} m, ATE {np.sqrt(np.mean(e**2)):.3f} m, max {e.max():.3f} m, "
          f"{stats}")
    assert s.distance_m > 2.4
    assert all(st.health is not LocalizerHealth.LOST for st in states)
    assert float(np.sqrt(np.mean(e**2))) < 0.05 and e.max() < 0.12
    assert stats["global_accepted"] >= 0.8 * stats["keyframes"]
