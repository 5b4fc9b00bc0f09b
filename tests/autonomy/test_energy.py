import numpy as np
import pytest

from server.autonomy.energy import EnergyMeter, joint_power_w
from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC


def test_eq2_against_hand_computation() -> None:
    """Four drive motors at 3 A and 0.8 rad/s, one hip at 5 A holding still, for 10 s."""
    cur = np.zeros((4, 5))
    rate = np.zeros((4, 5))
    cur[:, 4] = 3.0
    rate[:, 4] = 0.8
    cur[0, 0] = 5.0
    meter = EnergyMeter(SPEC)
    for k in range(100):
        meter.add(SensorFrame(t_s=0.1 * k, motor_currents_a=cur, joint_velocities_rad_s=rate), 0.1)
    drive = 4 * (3.0**2 * 0.30 + 3.0 * 0.030 * 160 * 0.8) * 10.0  # I^2 w + I k N omega
    hip = 5.0**2 * 0.25 * 10.0
    assert meter.total_j == pytest.approx(drive + hip)
    assert meter.per_joint_j[0, 0] == pytest.approx(hip)
    assert meter.hotel_j == pytest.approx(880.0 * 10.0)
    assert meter.kj_per_m(2.0) == pytest.approx((drive + hip) / 2000.0)
    assert np.isnan(meter.kj_per_m(0.0))


def test_bad_inputs() -> None:
    with pytest.raises(InvalidInput):
        EnergyMeter(SPEC).add(SensorFrame(t_s=0.0), -1.0)
    with pytest.raises(InvalidInput):
        joint_power_w(SPEC, np.zeros((4, 4)), np.zeros((4, 5)))
