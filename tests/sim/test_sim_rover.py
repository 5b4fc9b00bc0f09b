"""The PyBullet rover: settling, sensors, determinism (headless, fixed seeds, short runs)."""

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import JointCommand, RoverIO
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.sim.sim_rover import SimRover
from tests.sim.meshes import flat, make_site


def _drive(rover: SimRover, seconds: float, wheel_rad_s: float) -> list[np.ndarray]:
    cmd = JointCommand(wheel_speeds_rad_s=np.full(4, wheel_rad_s))
    track = []
    for _ in range(int(seconds / 0.05)):
        rover.command(cmd)
        rover.step(0.05)
        track.append(rover.truth().world_from_rover.position.copy())
    return track


def test_settles_level_with_weight_on_the_force_sensors() -> None:
    site = make_site(flat(8.0, 0.1), 0.1)
    with SimRover(site, start=(4.0, 4.0, 0.3), seed=1, lidar=False) as rover:
        assert isinstance(rover, RoverIO)
        f = rover.read()
        tr = rover.truth()
        roll, pitch, yaw = tr.world_from_rover.rpy()
        assert abs(roll) < 0.01 and abs(pitch) < 0.01 and yaw == pytest.approx(0.3, abs=0.01)
        assert tr.world_from_rover.z == pytest.approx(-SPEC.contact_z_nominal_m, abs=0.02)
        assert tr.in_contact.all()
        carried = (SPEC.total_mass_kg - 4 * SPEC.mass_below_force_sensor_kg) * 9.81
        assert f.wheel_wrenches_rover[:, 2].sum() == pytest.approx(carried, rel=0.03)
        assert np.abs(f.wheel_wrenches_rover[:, :2].sum(axis=0)).max() < 5.0
        assert f.accel_m_s2[2] == pytest.approx(9.81, abs=0.3)
        assert np.allclose(f.motor_currents_a, f.joint_torques_nm / 8.0 * np.array([1, 1, 1, 4, 5 / 3]), atol=1e-9)


def test_drives_straight_and_is_deterministic() -> None:
    site = make_site(flat(8.0, 0.1), 0.1)
    runs = []
    for _ in range(2):
        with SimRover(site, start=(3.0, 4.0, 0.0), seed=7, lidar=False) as rover:
            runs.append(np.array(_drive(rover, 3.0, 0.8)))
            frame = rover.read()
            runs.append(frame.gyro_rad_s)
    assert np.array_equal(runs[0], runs[2]) and np.array_equal(runs[1], runs[3])
    dx = runs[0][-1, 0] - 3.0
    print(f"drove {dx:.3f} m in 3 s at 0.1 m/s wheel speed")
    assert 0.25 < dx < 0.31
    assert abs(runs[0][-1, 1] - 4.0) < 0.02


def test_bad_start_and_dt() -> None:
    site = make_site(flat(8.0, 0.1), 0.1)
    with pytest.raises(InvalidInput, match="outside the site"):
        SimRover(site, start=(20.0, 4.0, 0.0), lidar=False)
    with SimRover(site, start=(4.0, 4.0, 0.0), lidar=False, settle=False) as rover, pytest.raises(InvalidInput):
        rover.step(-1.0)
