"""Settling on a ray-integrated map: a one-voxel OCCUPIED shell over an UNOBSERVED interior
(what the survey and SLAM integrators produce) must count as observed ground."""

import numpy as np

from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.settle_types import SettleReason
from server.autonomy.terrain_map import FREE, OCCUPIED, UNOBSERVED, TerrainMap


def _shell_map(z0: float) -> TerrainMap:
    m = TerrainMap.from_heightfield(np.full((81, 81), z0), 0.05)  # 4 m x 4 m plane
    h = 0.5 * m.resolution_m
    # As a ray integrator sees it: the voxel holding the surface is OCCUPIED, those above
    # FREE, the interior never observed.
    m.state = np.where(m.sdf > h, FREE, np.where(m.sdf > -h, OCCUPIED, UNOBSERVED)).astype(
        np.uint8)
    assert (m.state == OCCUPIED).any()
    return m


def test_flat_shell_map_settles_at_any_surface_offset() -> None:
    # Surface heights at different offsets inside a voxel: the contact may land in the upper
    # or lower part of the occupied shell voxel.
    for z0 in (0.0, 0.01, 0.02, 0.03, 0.04):
        res = Settler(_shell_map(z0), DEFAULT_SPEC).settle(
            np.array([2.0, 2.0]), np.array([2.0, 2.0]), np.array([0.0, 1.0]))
        assert res.reasons() == [SettleReason.OK, SettleReason.OK], z0
        assert np.allclose(res.contacts_world[..., 2], z0, atol=0.03)


def test_unscanned_ground_still_fails() -> None:
    m = _shell_map(0.0)
    m.state[:, 40:] = UNOBSERVED  # y >= 2 m never scanned
    res = Settler(m, DEFAULT_SPEC).settle(np.array([2.0]), np.array([2.2]), np.array([0.0]))
    assert res.reasons() == [SettleReason.UNOBSERVED]
