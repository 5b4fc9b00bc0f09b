import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.limb_kinematics import LimbLookupTable, contact_heights_m, planar_fk, planar_ik
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC


@settings(max_examples=60, deadline=None)
@given(limb=st.integers(0, 3), z=st.floats(SPEC.contact_z_max_extension_m, SPEC.contact_z_min_retraction_m),
       dx=st.floats(-0.1, 0.1))
def test_ik_fk_round_trip(limb: int, z: float, dx: float) -> None:
    x0 = SPEC.footprint_array[limb, 0] - SPEC.hip_array[limb, 0] + dx
    q = planar_ik(SPEC, limb, x0, z)
    assert np.allclose(planar_fk(SPEC, limb, q), [x0, z], atol=1e-9)
    # The ankle keeps the steering axis vertical; the knee is above the hip-ankle line.
    assert q[0] + q[1] + q[2] == pytest.approx(0.0, abs=1e-12)


def test_knees_point_outwards() -> None:
    q = LimbLookupTable.build(SPEC).nominal_angles(SPEC)
    # Upper link direction x = -sin(hip): forward for front limbs, backward for rear limbs.
    assert -np.sin(q[0, 0]) > 0.5 and -np.sin(q[3, 0]) < -0.5
    assert np.allclose(contact_heights_m(SPEC, q), SPEC.contact_z_nominal_m, atol=1e-6)


def test_table_rates_match_finite_difference() -> None:
    t = LimbLookupTable.build(SPEC)
    z = np.array([-0.9, -0.75, -0.6, -0.5])
    v = np.array([0.05, -0.05, 0.1, 0.0])
    dt = 1e-4
    dq = (t.angles(z + v * dt) - t.angles(z)) / dt
    assert np.allclose(t.joint_rates(z, v), dq, atol=2e-3)


def test_out_of_reach_raises() -> None:
    with pytest.raises(InvalidInput, match="out of reach"):
        planar_ik(SPEC, 0, 0.2, -2.0)
    with pytest.raises(InvalidInput):
        LimbLookupTable.build(SPEC, samples=2)
