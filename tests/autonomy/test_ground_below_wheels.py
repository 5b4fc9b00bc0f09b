"""GroundBelowWheels: the map's ground under each wheel where the rover actually is."""

import math

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.ground_below_wheels import GroundBelowWheels
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.terrain_map import TerrainMap
from server.autonomy.transforms import Pose

RES = 0.05


@pytest.fixture(scope="module")
def ridge() -> TerrainMap:
    # 6 m x 4 m, flat z = 0 with a 0.3 m crest for x >= 3 m (a vertical face at x = 3).
    h = np.zeros((121, 81))
    h[60:, :] = 0.3
    return TerrainMap.from_heightfield(h, RES)


def test_wheels_read_the_ground_where_they_are(ridge: TerrainMap) -> None:
    g = GroundBelowWheels(ridge, SPEC)
    # R at x = 1.5 heading +x: every wheel on the flat.
    z = g.contact_z(Pose.from_xyz_rpy(1.5, 2.0, 0.75, 0, 0, 0))
    assert z is not None and np.allclose(z, 0.0, atol=0.02)
    # R at x = 4.5: every wheel well up on the crest.
    z = g.contact_z(Pose.from_xyz_rpy(4.5, 2.0, 0.75, 0, 0, 0))
    assert z is not None and np.allclose(z, 0.3, atol=0.02)
    # Front wheels (x_R = +0.55) on the crest, rear ones below: per wheel, not per pose.
    z = g.contact_z(Pose.from_xyz_rpy(3.0, 2.0, 0.75, 0, 0, 0))
    assert z is not None
    assert z[[0, 1]] == pytest.approx([0.3, 0.3], abs=0.02)
    assert z[[2, 3]] == pytest.approx([0.0, 0.0], abs=0.02)
    # Turned by 180 deg, the same spot swaps them.
    z = g.contact_z(Pose.from_xyz_rpy(3.0, 2.0, 0.75, 0, 0, math.pi))
    assert z is not None and z[[2, 3]] == pytest.approx([0.3, 0.3], abs=0.02)


def test_a_wheel_just_beside_the_face_reads_the_foot_not_the_crest(ridge: TerrainMap) -> None:
    # A wheel that rolled off the crest lands at its foot; its nominal contact may still
    # lie a few cm over the crest. The lowest ground within wheel radius + 0.1 m counts.
    g = GroundBelowWheels(ridge, SPEC)
    x_front = 3.0 + 0.15  # the front wheels' nominal contacts 15 cm onto the crest
    z = g.contact_z(Pose.from_xyz_rpy(x_front - SPEC.footprint_m[0][0], 2.0, 0.75, 0, 0, 0))
    assert z is not None and z[0] == pytest.approx(0.0, abs=0.02)
    assert g.contact_z(Pose.from_xyz_rpy(0.2, 2.0, 0.75, 0, 0, 0)) is None  # off the map


def test_bad_search_radius(ridge: TerrainMap) -> None:
    with pytest.raises(InvalidInput, match="search_radius_m"):
        GroundBelowWheels(ridge, SPEC, search_radius_m=0.0)
