"""MotionPrior: wheel + limb encoder translation between sweeps (active suspension)."""

import numpy as np
import pytest

from server.autonomy.limb_kinematics import LimbLookupTable, planar_ik
from server.autonomy.localization.motion_prior import MotionPrior
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC

SPEC = DEFAULT_SPEC
TABLE = LimbLookupTable.build(SPEC)


def _frame(t_s: float, contact_z_m: np.ndarray, wheel_rad: np.ndarray | float = 0.0,
           steer_rad: np.ndarray | float = 0.0, gyro: tuple[float, float, float] = (0, 0, 0),
           ) -> SensorFrame:
    q = np.zeros((4, 5))
    q[:, :3] = TABLE.angles(np.asarray(contact_z_m, float))
    q[:, 3] = steer_rad
    q[:, 4] = wheel_rad
    return SensorFrame(t_s=t_s, joint_positions_rad=q, gyro_rad_s=np.asarray(gyro, float))


def test_contacts_follow_limb_kinematics() -> None:
    prior = MotionPrior(SPEC)
    q = _frame(0.0, np.full(4, -0.9)).joint_positions_rad
    c = prior.contacts_rover(q)
    assert np.allclose(c[:, :2], SPEC.footprint_array, atol=1e-6)
    assert np.allclose(c[:, 2], -0.9, atol=1e-3)
    # No limb encoders (all zeros is outside the stroke): the nominal footprint.
    c0 = prior.contacts_rover(np.zeros((4, 5)))
    assert np.allclose(c0[:, 2], SPEC.contact_z_nominal_m)


@pytest.mark.parametrize("dz_m", [0.08, -0.05])
def test_body_rising_on_its_legs_is_translation(dz_m: float) -> None:
    # Active suspension, wheels still: the contacts go down by dz in R, so the body rose dz.
    # (The old planar prior said "no motion" with a 2 mm sigma: the estimate lagged truth z.)
    prior = MotionPrior(SPEC)
    z0 = SPEC.contact_z_nominal_m
    for k in range(11):
        prior.add(_frame(0.02 * k, np.full(4, z0 - dz_m * k / 10)), 0.0 if k == 0 else 0.02)
    assert prior.prev_from_cur[2, 3] == pytest.approx(dz_m, abs=2e-3)
    assert abs(prior.prev_from_cur[0, 3]) < 1e-3 and abs(prior.prev_from_cur[1, 3]) < 1e-3
    sigma_z = np.sqrt(prior.covariance()[5, 5])
    assert sigma_z > 0.05 * abs(dz_m)


def test_limbs_reaching_forward_with_wheels_still_move_the_body_back() -> None:
    # Every contact moves +dx in R by the limbs alone (no wheel roll): the ground holds the
    # contacts, so the body moved -dx.
    prior = MotionPrior(SPEC)
    z0 = SPEC.contact_z_nominal_m
    dx_hip = SPEC.footprint_array[:, 0] - SPEC.hip_array[:, 0]
    for k in range(11):
        q = np.zeros((4, 5))
        q[:, :3] = [planar_ik(SPEC, i, dx_hip[i] + 0.004 * k, z0) for i in range(4)]
        prior.add(SensorFrame(t_s=0.05 * k, joint_positions_rad=q, gyro_rad_s=np.zeros(3)),
                  0.0 if k == 0 else 0.05)
    assert np.allclose(prior.prev_from_cur[:3, 3], [-0.04, 0.0, 0.0], atol=1e-6)
    assert prior.travel_m == 0.0
    assert np.sqrt(prior.covariance()[3, 3]) > 0.002


def test_turning_in_place_does_not_translate() -> None:
    # Wheels steered tangentially round the centre, rolling at the yaw rate times the
    # footprint radius: pure yaw.
    prior = MotionPrior(SPEC)
    z = np.full(4, SPEC.contact_z_nominal_m)
    fp = SPEC.footprint_array
    steer = np.arctan2(fp[:, 0], -fp[:, 1])  # tangent direction for +yaw
    radius = np.hypot(fp[:, 0], fp[:, 1])
    rate = 0.3
    for k in range(21):
        wheel = rate * 0.05 * k * radius / SPEC.wheel_radius_m
        prior.add(_frame(0.05 * k, z, wheel_rad=wheel, steer_rad=steer, gyro=(0, 0, rate)),
                  0.0 if k == 0 else 0.05)
    assert np.linalg.norm(prior.prev_from_cur[:3, 3]) < 2e-3
    assert np.arctan2(prior.prev_from_cur[1, 0], prior.prev_from_cur[0, 0]) == \
        pytest.approx(0.3, abs=1e-6)


def test_rolling_straight_and_backwards_with_flipped_steering() -> None:
    z = np.full(4, SPEC.contact_z_nominal_m)
    fwd, back = MotionPrior(SPEC), MotionPrior(SPEC)
    for k in range(11):
        dt = 0.0 if k == 0 else 0.1
        fwd.add(_frame(0.1 * k, z, wheel_rad=0.4 * k), dt)
        # Steering at +pi and wheels turning backwards is the same forward motion.
        back.add(_frame(0.1 * k, z, wheel_rad=-0.4 * k, steer_rad=np.pi), dt)
    d = 4.0 * SPEC.wheel_radius_m
    assert np.allclose(fwd.prev_from_cur[:3, 3], [d, 0.0, 0.0], atol=1e-9)
    assert np.allclose(back.prev_from_cur[:3, 3], [d, 0.0, 0.0], atol=1e-9)
    assert fwd.travel_m == pytest.approx(d)
