import dataclasses

import numpy as np
import pytest

from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec


def test_numbers_match_rover_md() -> None:
    s = RoverSpec()
    assert s.total_mass_kg == pytest.approx(120.0)
    assert s.footprint_array.shape == (4, 2)
    assert s.conformable_feature_m == pytest.approx(1.5 * s.wheel_diameter_m)
    assert s.limb_stroke_m == pytest.approx(0.60)
    assert s.contact_z_max_extension_m < s.contact_z_nominal_m < s.contact_z_min_retraction_m
    # Steps the wheels roll up (measured in tests/sim/test_step_climb.py): locked limbs climb
    # less than active suspension, both far less than the limbs conform to.
    assert 0 < s.step_climb_passive_m < s.step_climb_active_m < s.conformable_feature_m


def test_spec_is_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT_SPEC.wheel_radius_m = 1.0  # type: ignore[misc]


def test_motor_current_and_power() -> None:
    m = DEFAULT_SPEC.drive_motor
    i = m.current_a(9.6)  # 9.6 N m at the wheel
    assert float(i) == pytest.approx(9.6 / (0.030 * 160))
    p = m.power_w(2.0, 1.0)
    assert float(p) == pytest.approx(4 * 0.30 + 2.0 * 0.030 * 160 * 1.0)
    assert np.allclose(DEFAULT_SPEC.lidar.elevations_rad()[[0, -1]], np.deg2rad([10.67, -30.67]))


def test_thermal_model_holds_on_flat_ground_but_a_stall_overheats() -> None:
    th = DEFAULT_SPEC.thermal
    r = DEFAULT_SPEC.limb_motor.resistance_ohm
    hold_w, stall_w = 22.0**2 * r, 60.0**2 * r  # hip current holding the rover / stalled
    assert th.ambient_c + th.k_per_w * hold_w < th.limit_c - 20.0
    steady = th.ambient_c + th.k_per_w * stall_w
    t_to_limit = -th.time_constant_s * np.log(1 - (th.limit_c - th.ambient_c) / (steady - th.ambient_c))
    assert t_to_limit < 40.0
