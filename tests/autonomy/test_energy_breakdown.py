import numpy as np
import pytest

from server.autonomy.energy import EnergyMeter, motor_constants
from server.autonomy.energy_breakdown import EnergyBreakdown
from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC


def _frame(cur: np.ndarray, rate: np.ndarray) -> SensorFrame:
    return SensorFrame(t_s=0.0, motor_currents_a=cur, joint_velocities_rad_s=rate)


def test_terms_groups_and_activities_by_hand() -> None:
    """A hip holding at 20 A while the rover stands 4 s, then drives 6 s with the wheels
    at 3 A and 0.8 rad/s and one knee lowering (negative mechanical power)."""
    r, k, n = motor_constants(SPEC)
    meter = EnergyMeter(SPEC)
    hold = np.zeros((4, 5))
    hold[0, 0] = 20.0
    zero = np.zeros((4, 5))
    for _ in range(40):
        meter.add(_frame(hold, zero), 0.1, "plan")
    drive_cur, drive_rate = hold.copy(), np.zeros((4, 5))
    drive_cur[:, 4], drive_rate[:, 4] = 3.0, 0.8
    drive_cur[1, 1], drive_rate[1, 1] = 10.0, -0.05
    for _ in range(60):
        meter.add(_frame(drive_cur, drive_rate), 0.1, "drive")
    acts = meter.breakdown.to_dict()["activities"]
    assert set(acts) == {"plan", "drive"}
    assert acts["plan"]["time_s"] == pytest.approx(4.0)
    assert acts["plan"]["limb_copper_j"] == pytest.approx(20.0**2 * r[0, 0] * 4.0)
    assert acts["plan"]["wheel_copper_j"] == 0.0
    d = acts["drive"]
    assert d["limb_copper_j"] == pytest.approx((20.0**2 * r[0, 0] + 10.0**2 * r[1, 1]) * 6.0)
    assert d["limb_mech_neg_j"] == pytest.approx(10.0 * k[1, 1] * n[1, 1] * -0.05 * 6.0)
    assert d["limb_mech_pos_j"] == 0.0
    assert d["wheel_copper_j"] == pytest.approx(4 * 9.0 * r[0, 4] * 6.0)
    assert d["wheel_mech_pos_j"] == pytest.approx(4 * 3.0 * k[0, 4] * n[0, 4] * 0.8 * 6.0)
    # The breakdown is the same energy as eq. (2), only split.
    assert meter.breakdown.total_j == pytest.approx(meter.total_j)
    parts = sum(v for a in acts.values() for key, v in a.items() if key != "time_s")
    assert parts == pytest.approx(meter.total_j)


def test_unlabelled_steps_and_bad_shapes() -> None:
    meter = EnergyMeter(SPEC)
    meter.add(_frame(np.ones((4, 5)), np.zeros((4, 5))), 0.5)
    assert list(meter.breakdown.to_dict()["activities"]) == ["unlabelled"]
    with pytest.raises(InvalidInput, match="4, 5"):
        EnergyBreakdown(np.ones((4, 4)), np.ones((4, 5)))
