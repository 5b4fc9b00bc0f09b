"""Sensor models of the simulated rover: IMU noise and bias, motor currents, winding heat.

IMU in R (at R's origin): gyro = omega + bias + noise; accel = specific force (a - g) + bias
+ noise, so a level rover at rest reads +9.81 m/s^2 on z. Motor current I = tau / (k_emf N).
Winding temperature: first order, dT/dt = (k P_loss - (T - T_amb)) / tau with
P_loss = I^2 w, integrated exactly over each step. Arrays (4, 5) are limbs x joints.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.energy import motor_constants
from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import RoverSpec

GRAVITY_M_S2 = 9.81
_GRAVITY_UP = np.array([0.0, 0.0, GRAVITY_M_S2])
NOISE_BLOCK = 1000
"""IMU samples whose noise is drawn from the rng at once (10 s at 100 Hz)."""


class ImuModel:
    """100 Hz IMU with a per-run constant bias and white noise, all from one seeded rng.

    Args:
        spec: Rover (IMU noise and bias sigmas).
        rng: Random generator (seeded by the simulator).
    """

    def __init__(self, spec: RoverSpec, rng: np.random.Generator) -> None:
        self.spec = spec.imu
        self.rng = rng
        self.gyro_bias = rng.normal(0.0, self.spec.gyro_bias_sigma_rad_s, 3)
        self.accel_bias = rng.normal(0.0, self.spec.accel_bias_sigma_m_s2, 3)
        self._noise_scale = np.array([self.spec.gyro_noise_rad_s] * 3 + [self.spec.accel_noise_m_s2] * 3)
        self._noise = np.empty((0, 6))
        self._next = 0

    def _draw_noise(self) -> np.ndarray:
        """(6,) gyro then accel white noise of the next sample.

        Drawn from the rng in blocks of NOISE_BLOCK samples: the same numbers, in the same
        order, as two ``normal(0, sigma, 3)`` calls per sample (numpy's ``normal`` is
        ``loc + scale * standard_normal``), at a fraction of the per-call cost.
        """
        if self._next >= len(self._noise):
            self._noise = self.rng.standard_normal((NOISE_BLOCK, 6)) * self._noise_scale
            self._next = 0
        row = self._noise[self._next]
        self._next += 1
        return row

    def measure(self, rover_from_world: np.ndarray, omega_world: np.ndarray,
                accel_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample from the true motion.

        Args:
            rover_from_world: (3, 3) rotation G -> R.
            omega_world: (3,) angular velocity of R in G (rad/s).
            accel_world: (3,) linear acceleration of R's origin in G (m/s^2).

        Returns:
            ``(gyro_rad_s, accel_m_s2)`` in R.
        """
        noise = self._draw_noise()
        gyro = rover_from_world @ omega_world + self.gyro_bias
        gyro = gyro + noise[:3]
        specific = rover_from_world @ (accel_world + _GRAVITY_UP)
        accel = specific + self.accel_bias + noise[3:]
        return gyro, accel


class MotorModel:
    """Currents from joint torques and the winding thermal state of all 20 motors.

    Args:
        spec: Rover motors and thermal model.
        heat_scale: (4, 5) multiplier on the thermal resistance (fault injection; 1 = nominal).
    """

    def __init__(self, spec: RoverSpec, heat_scale: np.ndarray | None = None) -> None:
        self.spec = spec
        self.resistance, self.k_emf, self.gear = motor_constants(spec)
        self.heat_scale = np.ones((4, 5)) if heat_scale is None else np.asarray(heat_scale, float)
        if self.heat_scale.shape != (4, 5):
            raise InvalidInput(f"heat_scale must be (4, 5), got {self.heat_scale.shape}")
        self.temps_c = np.full((4, 5), spec.thermal.ambient_c)
        self._heat_gain = spec.thermal.k_per_w * self.heat_scale
        self._nm_per_a = self.k_emf * self.gear
        self._ambient_c = spec.thermal.ambient_c
        self._time_constant_s = spec.thermal.time_constant_s
        self._decay_dt = -1.0
        self._decay = 1.0

    def currents_a(self, torques_nm: np.ndarray) -> np.ndarray:
        """(4, 5) motor currents I = tau / (k_emf N) (A)."""
        return np.asarray(torques_nm, float) / self._nm_per_a

    def heat(self, currents_a: np.ndarray, dt: float) -> np.ndarray:
        """Advance winding temperatures by dt (s) at constant currents; returns temps (C)."""
        if dt != self._decay_dt:
            self._decay_dt = dt
            self._decay = float(np.exp(-dt / self._time_constant_s))
        currents = np.asarray(currents_a, float)
        t_ss = self._ambient_c + self._heat_gain * (currents * currents * self.resistance)
        self.temps_c = t_ss + (self.temps_c - t_ss) * self._decay
        return self.temps_c
