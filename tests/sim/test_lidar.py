import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import rpy_to_matrix
from server.sim.lidar import LidarModel, beam_directions
from server.sim.raycast import MeshRaycaster
from server.sim.rover_body import rover_body_mesh

SPEC = DEFAULT_SPEC
BODY_Z = 0.75  # chassis centre above the plane (m)


def _plane(size: float = 200.0) -> tuple[np.ndarray, np.ndarray]:
    h = size / 2
    v = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], float)
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def _pose(x: float = 0.0, y: float = 0.0, z: float = BODY_Z, yaw: float = 0.0) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rpy_to_matrix(0.0, 0.0, yaw)
    t[:3, 3] = (x, y, z)
    return t


@pytest.fixture(scope="module")
def model() -> LidarModel:
    return LidarModel(SPEC, *_plane(), seed=3)


def test_flat_plane_ranges_match_mount_height(model: LidarModel) -> None:
    scan = model.scan(_pose(2.0, -1.0, yaw=0.7), t_s=0.1)
    p = scan.points_sensor
    r = np.linalg.norm(p, axis=1)
    assert p.shape[0] > 10_000
    h = BODY_Z + SPEC.lidar.mount_in_rover_m[2]
    # Every return is on the plane z = -h in L, within noise along the ray.
    elev = np.arcsin(p[:, 2] / r)
    els = SPEC.lidar.elevations_rad()
    beam = np.argmin(np.abs(elev[:, None] - els[None, :]), axis=1)
    expected = h / np.sin(-els[beam])
    err = r - expected
    assert np.all(els[beam] < 0), "upward beams must miss a plane below the sensor"
    assert abs(float(np.mean(err))) < 0.002
    assert float(np.std(err)) == pytest.approx(SPEC.lidar.range_noise_m, rel=0.05)
    # The steepest beam sees the plane at h / sin(30.67 deg) ~ 2.16 m.
    steep = beam == len(els) - 1
    assert float(np.median(r[steep])) == pytest.approx(h / np.sin(np.deg2rad(30.67)), abs=0.005)
    # Beams that reach farther than max range are dropped.
    assert float(r.max()) <= SPEC.lidar.max_range_m + 0.2


def test_noise_is_deterministic_per_seed_and_time(model: LidarModel) -> None:
    a = model.scan(_pose(), t_s=0.5).points_sensor
    b = model.scan(_pose(), t_s=0.5).points_sensor
    other = LidarModel(SPEC, *_plane(), seed=3).scan(_pose(), t_s=0.5).points_sensor
    c = model.scan(_pose(), t_s=0.6).points_sensor
    d = LidarModel(SPEC, *_plane(), seed=4).scan(_pose(), t_s=0.5).points_sensor
    assert np.array_equal(a, b) and np.array_equal(a, other)
    assert a.shape == c.shape and not np.allclose(a, c)
    assert a.shape == d.shape and not np.allclose(a, d)


def test_mask_removes_every_body_hit(model: LidarModel) -> None:
    # Cast against plane + rover body placed at the pose: every ray whose first hit is the
    # body must be in the mask, and the mask must not remove much more than that.
    pose = _pose(1.0, 2.0, yaw=-0.4)
    bv, bt = rover_body_mesh(SPEC)
    bv_w = bv @ pose[:3, :3].T + pose[:3, 3]
    pv, pt = _plane()
    both = MeshRaycaster(np.vstack([pv, bv_w]), np.vstack([pt, bt + len(pv)]))
    terrain = MeshRaycaster(pv, pt)
    w_l = model.world_from_lidar(pose)
    d = beam_directions(SPEC) @ w_l[:3, :3].T
    o = np.broadcast_to(w_l[:3, 3], d.shape)
    r_both, _ = both.cast(o, d)
    r_terr, _ = terrain.cast(o, d)
    body_hit = r_both < r_terr - 1e-3
    assert body_hit.sum() > 500, "rear-facing low beams see the chassis top"
    assert np.all(model.body_mask[body_hit])
    assert model.body_mask.sum() < 1.6 * body_hit.sum()
    # The returned cloud has no point on the body: all lie on the plane.
    p = model.scan(pose, t_s=0.0).points_sensor @ w_l[:3, :3].T + w_l[:3, 3]
    assert np.all(np.abs(p[:, 2]) < 0.15)
    assert p.shape[0] == int(np.sum(np.isfinite(r_terr) & ~model.body_mask))


def test_bad_pose_is_rejected(model: LidarModel) -> None:
    with pytest.raises(InvalidInput, match="4x4"):
        model.scan(np.eye(3), 0.0)
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(InvalidInput, match="orthonormal"):
        model.scan(bad, 0.0)
    nan = np.eye(4)
    nan[0, 3] = np.nan
    with pytest.raises(InvalidInput):
        model.scan(nan, 0.0)


def test_threaded_sweep_equals_the_direct_one_and_shares_the_bvh() -> None:
    v, t = _plane()
    caster = MeshRaycaster(v, t)
    model = LidarModel(SPEC, v, t, seed=3, raycaster=caster)
    try:
        pose = _pose(0.5, -0.2, yaw=0.3)
        futures = [model.start_scan(pose, t_s=0.1 * k) for k in range(3)]
        direct = [model.scan(pose, t_s=0.1 * k) for k in range(3)]
        for fut, ref in zip(futures, direct, strict=True):
            got = fut.result()
            assert got.t_s == ref.t_s
            assert np.array_equal(got.points_sensor, ref.points_sensor)
        assert model._raycaster is caster
        with pytest.raises(InvalidInput, match="4x4"):
            model.start_scan(np.eye(3), 0.0).result()
    finally:
        model.close()
        model.close()
