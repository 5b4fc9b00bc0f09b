"""Simulated sensor models: the IMU's block-drawn noise and the motors' thermal model."""

import numpy as np

from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.sim.sensors import NOISE_BLOCK, ImuModel, MotorModel


def test_imu_noise_equals_two_normal_draws_per_sample_across_blocks() -> None:
    imu = ImuModel(SPEC, np.random.default_rng(7))
    ref = np.random.default_rng(7)
    ref.normal(0.0, SPEC.imu.gyro_bias_sigma_rad_s, 3)
    ref.normal(0.0, SPEC.imu.accel_bias_sigma_m_s2, 3)
    rot = np.eye(3)[[1, 0, 2]] * np.array([1.0, -1.0, 1.0])[:, None]  # a rotation about z
    omega, acc = np.array([0.01, -0.02, 0.3]), np.array([0.1, 0.0, -0.2])
    for _ in range(NOISE_BLOCK + 5):  # crosses a block boundary
        gyro, accel = imu.measure(rot, omega, acc)
        g_ref = rot @ omega + imu.gyro_bias + ref.normal(0.0, SPEC.imu.gyro_noise_rad_s, 3)
        a_ref = rot @ (acc + np.array([0.0, 0.0, 9.81])) + imu.accel_bias + \
            ref.normal(0.0, SPEC.imu.accel_noise_m_s2, 3)
        assert np.array_equal(gyro, g_ref) and np.array_equal(accel, a_ref)


def test_winding_temperature_follows_the_exact_first_order_step() -> None:
    motors = MotorModel(SPEC)
    tau = np.full((4, 5), 40.0)
    i = motors.currents_a(tau)
    r, k, n = motors.resistance, motors.k_emf, motors.gear
    assert np.allclose(i, tau / (k * n))
    th = SPEC.thermal
    t = np.full((4, 5), th.ambient_c)
    for _ in range(100):
        motors.heat(i, 0.5)
        t_ss = th.ambient_c + th.k_per_w * i**2 * r
        t = t_ss + (t - t_ss) * np.exp(-0.5 / th.time_constant_s)
    assert np.allclose(motors.temps_c, t, rtol=0, atol=1e-12)
    assert (motors.temps_c > th.ambient_c + 1e-3).all()
