"""The stance ground: the LiDAR's blind disk filled with the plane of the rover's wheels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.stance_ground import fill_stance_ground, lidar_blind_radius_m, stance_plane
from server.autonomy.terrain_map import FREE, OCCUPIED, UNOBSERVED, TerrainMap
from server.autonomy.transforms import Pose


def _lidar_like_map(z0: float = 0.2) -> TerrainMap:
    """A 10 m plane at z0 seen only beyond 2.5 m of (5, 5): a shell over UNOBSERVED, as
    a LiDAR standing at (5, 5) leaves it."""
    m = TerrainMap.from_heightfield(np.full((101, 101), z0), 0.1)
    h = 0.5 * m.resolution_m
    state = np.where(m.sdf > h, FREE, np.where(m.sdf > -h, OCCUPIED, UNOBSERVED)).astype(np.uint8)
    x = m.origin[0] + m.resolution_m * np.arange(state.shape[0])
    y = m.origin[1] + m.resolution_m * np.arange(state.shape[1])
    blind = np.hypot(x[:, None] - 5.0, y[None, :] - 5.0) < 2.5
    state[blind] = UNOBSERVED
    m.state = state
    return m


def test_blind_radius_follows_the_lidar_mount_and_lowest_beam() -> None:
    mx, my, mz = DEFAULT_SPEC.lidar.mount_in_rover_m
    h = mz - DEFAULT_SPEC.contact_z_nominal_m
    want = h / math.tan(math.radians(-DEFAULT_SPEC.lidar.elevation_min_deg)) + math.hypot(mx, my)
    assert lidar_blind_radius_m(DEFAULT_SPEC) == pytest.approx(want)
    assert 1.5 < want < 3.0


@settings(max_examples=20, deadline=None)
@given(z=st.floats(-1.0, 1.0), roll=st.floats(-0.2, 0.2), pitch=st.floats(-0.2, 0.2),
       yaw=st.floats(-math.pi, math.pi))
def test_stance_plane_holds_the_four_wheel_contacts(z: float, roll: float, pitch: float,
                                                    yaw: float) -> None:
    pose = Pose.from_xyz_rpy(3.0, -2.0, z, roll, pitch, yaw)
    a, b, c = stance_plane(pose, DEFAULT_SPEC)
    fp = DEFAULT_SPEC.footprint_array
    pts = np.column_stack([fp, np.full(4, DEFAULT_SPEC.contact_z_nominal_m)])
    m = pose.matrix()
    g = pts @ m[:3, :3].T + m[:3, 3]
    # Four points of a rigid rectangle are coplanar: the plane passes through all of them.
    np.testing.assert_allclose(a + b * g[:, 0] + c * g[:, 1], g[:, 2], atol=1e-9)


def test_rover_settles_on_its_stance_ground_but_not_without_it() -> None:
    tmap = _lidar_like_map(z0=0.2)
    pose = Pose.from_xyz_rpy(5.0, 5.0, 0.2 - DEFAULT_SPEC.contact_z_nominal_m, 0.0, 0.0, 0.3)
    x, y, yaw = np.array([5.0, 5.5]), np.array([5.0, 4.6]), np.array([0.3, 2.0])
    before = Settler(tmap, DEFAULT_SPEC).settle(x, y, yaw)
    assert not before.ok.any()  # the blind disk: no LiDAR return under the wheels
    filled = fill_stance_ground(tmap, pose, DEFAULT_SPEC)
    after = Settler(filled, DEFAULT_SPEC).settle(x, y, yaw)
    assert after.ok.all()
    np.testing.assert_allclose(after.contacts_world[..., 2], 0.2, atol=0.03)
    # The input map is unchanged, observed columns are untouched.
    assert (tmap.state == _lidar_like_map(z0=0.2).state).all()
    far = np.hypot(*np.meshgrid(tmap.origin[0] + 0.1 * np.arange(101) - 5.0,
                                tmap.origin[1] + 0.1 * np.arange(101) - 5.0, indexing="ij")) > 3.5
    assert (filled.state[far] == tmap.state[far]).all()
    assert (filled.sdf[far] == tmap.sdf[far]).all()
    assert filled.metadata["stance_ground"]["columns"] > 0


def test_an_observed_obstacle_in_the_disk_stays() -> None:
    """A column the LiDAR saw keeps its own data: the plane never paints over a rock."""
    tmap = _lidar_like_map(z0=0.0)
    i = int(round((6.0 - tmap.origin[0]) / tmap.resolution_m))
    j = int(round((5.0 - tmap.origin[1]) / tmap.resolution_m))
    k = int(round((0.5 - tmap.origin[2]) / tmap.resolution_m))
    tmap.state[i, j, k] = OCCUPIED
    tmap.sdf[i, j, k] = -0.01
    pose = Pose.from_xyz_rpy(5.0, 5.0, -DEFAULT_SPEC.contact_z_nominal_m, 0.0, 0.0, 0.0)
    filled = fill_stance_ground(tmap, pose, DEFAULT_SPEC)
    assert filled.state[i, j, k] == OCCUPIED
    assert (filled.state[i, j] == tmap.state[i, j]).all()
    assert (filled.sdf[i, j] == tmap.sdf[i, j]).all()


def test_a_map_without_blind_columns_is_returned_as_is() -> None:
    tmap = TerrainMap.from_heightfield(np.zeros((41, 41)), 0.1)
    pose = Pose.from_xyz_rpy(2.0, 2.0, 0.75, 0.0, 0.0, 0.0)
    assert fill_stance_ground(tmap, pose, DEFAULT_SPEC) is tmap
