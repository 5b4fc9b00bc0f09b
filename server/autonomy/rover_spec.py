"""The rover's numbers: one frozen dataclass, read by planner, sim, console and metrics.

Every rover number lives here and nowhere else (see ``shared/design/ROVER.md``). Frames:
rover frame R has x forward, y left, z up, origin at the chassis box centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class MotorSpec:
    """A DC motor behind a gearbox.

    Attributes:
        resistance_ohm: Winding resistance w_j of eq. (2).
        k_emf_vs_per_rad: Back-emf constant (equals the torque constant in SI, N m / A).
        gear_ratio: Gear ratio N_j (motor turns per joint turn).
    """

    resistance_ohm: float
    k_emf_vs_per_rad: float
    gear_ratio: float

    def current_a(self, joint_torque_nm: np.ndarray | float) -> np.ndarray | float:
        """Motor current from joint torque: I = tau / (k_emf * N)."""
        return np.asarray(joint_torque_nm) / (self.k_emf_vs_per_rad * self.gear_ratio)

    def power_w(
        self, current_a: np.ndarray | float, joint_speed_rad_s: np.ndarray | float
    ) -> np.ndarray | float:
        """Electrical power of eq. (2): I^2 w + I k_emf N omega (omega is the joint rate)."""
        i = np.asarray(current_a)
        w = np.asarray(joint_speed_rad_s)
        return i * i * self.resistance_ohm + i * self.k_emf_vs_per_rad * self.gear_ratio * w


@dataclass(frozen=True)
class ThermalSpec:
    """First-order winding thermal model (paper V: overheating ends a trial).

    ``k_per_w`` is 0.5 K/W, not ROVER.md's 2.0: with 2.0 a hip motor carrying its share of
    the 120 kg rover on flat ground (~22 A, ~120 W of copper loss, measured in the simulator)
    settles at ~280 C and ends every drive after ~70 s, yet the paper's rover drove tens of
    metres per trial with 2 overheating failures in 38. At 0.5 K/W holding settles at ~95 C,
    while a limb stalled against a face (~60 A, ~900 W) still passes 130 C within ~30 s.
    """

    k_per_w: float = 0.5
    time_constant_s: float = 120.0
    ambient_c: float = 35.0
    limit_c: float = 130.0


@dataclass(frozen=True)
class LidarSpec:
    """Velodyne HDL-32E-like spinning LiDAR, mounted in R."""

    beams: int = 32
    elevation_max_deg: float = 10.67
    elevation_min_deg: float = -30.67
    rate_hz: float = 10.0
    azimuth_steps: int = 1024
    range_noise_m: float = 0.02
    max_range_m: float = 70.0
    mount_in_rover_m: tuple[float, float, float] = (0.30, 0.0, 0.35)

    def elevations_rad(self) -> np.ndarray:
        """Beam elevation angles, evenly spaced from max to min (rad)."""
        return np.deg2rad(np.linspace(self.elevation_max_deg, self.elevation_min_deg, self.beams))


@dataclass(frozen=True)
class SurveyScannerSpec:
    """Leica BLK360-like tripod survey scanner."""

    height_m: float = 1.5
    horizontal_fov_deg: float = 360.0
    vertical_fov_deg: float = 300.0
    step_deg: float = 0.25
    range_noise_m: float = 0.004
    max_range_m: float = 60.0


@dataclass(frozen=True)
class ImuSpec:
    rate_hz: float = 100.0
    gyro_noise_rad_s: float = 0.005
    accel_noise_m_s2: float = 0.05
    # Per-axis constant bias, drawn per run from N(0, sigma) with the sim's seed.
    gyro_bias_sigma_rad_s: float = 0.002
    accel_bias_sigma_m_s2: float = 0.02


@dataclass(frozen=True)
class RoverSpec:
    """Geometry, limb limits, wheel/hub shape, motors, thermal model and sensor mounts.

    Limbs are numbered 1 front-left, 2 front-right, 3 rear-right, 4 rear-left; arrays
    indexed by limb use index ``i - 1``.
    """

    # Mass (kg)
    chassis_mass_kg: float = 72.0
    limb_mass_kg: float = 12.0
    # Chassis box (m), frame R at its centre
    chassis_size_m: tuple[float, float, float] = (0.90, 0.60, 0.25)
    # Hip mounts in R (m), limbs 1..4
    hip_mounts_m: tuple[tuple[float, float, float], ...] = (
        (0.35, 0.25, 0.0),
        (0.35, -0.25, 0.0),
        (-0.35, -0.25, 0.0),
        (-0.35, 0.25, 0.0),
    )
    # Links (m)
    upper_link_m: float = 0.45
    lower_link_m: float = 0.45
    steering_link_m: float = 0.15
    # Limb link cross-section, modelled as a cylinder (m); used for the LiDAR self-mask.
    limb_link_radius_m: float = 0.04
    # Wheel and hub (m)
    wheel_radius_m: float = 0.125
    wheel_width_m: float = 0.10
    hub_radius_m: float = 0.07
    hub_length_m: float = 0.06
    # Least ESDF clearance (m) the hubs keep from the mapped terrain at every pose of a
    # motion (``server/autonomy/hub_clearance.py``: probe spheres of the hub radius on the
    # hub's axis); negative lets a probe overlap the map's surface by that much, -inf turns
    # the test off (the code before its calibration). Fitted on tuning seeds by
    # ``rover bench conservatism-calibrate`` (0.0 m), then backed off to off: it cut planning
    # success on evaluation seeds by 12.5 points (``CALIBRATION_PROVENANCE``).
    hub_clearance_m: float = -math.inf
    # Nominal footprint: wheel contacts in R (x, y), limbs 1..4
    footprint_m: tuple[tuple[float, float], ...] = (
        (0.55, 0.45),
        (0.55, -0.45),
        (-0.55, -0.45),
        (-0.55, 0.45),
    )
    # Limb saturation: wheel contact height in R (m). Retraction is the highest a contact
    # can be (least negative), extension the lowest.
    contact_z_min_retraction_m: float = -0.45
    contact_z_max_extension_m: float = -1.05
    contact_z_nominal_m: float = -0.75
    conformable_feature_m: float = 0.375
    # Tallest vertical step (a face steeper than ~70 deg) a wheel climbs head-on, measured in
    # the simulator (tests/sim/test_step_climb.py): with locked limbs the rear wheels stall
    # at 0.125 m, with active suspension at 0.175 m. Far below the conformable feature height:
    # the suspension conforms to features, the wheels still have to roll up their faces.
    # The conservatism calibration fitted 0.125 m for the active figure and was backed off
    # (planning success, ``CALIBRATION_PROVENANCE``).
    step_climb_passive_m: float = 0.10
    step_climb_active_m: float = 0.15
    # A wheel's climb steeper than this on average over one wheel radius (plus a pose step)
    # is a face, which it rolls up only to the step heights above; a gentler climb is a
    # slope. In the simulator
    # active suspension rolls up 0.3 m at 60 deg and 0.2 m at 70 deg but stalls at 0.3 m at
    # 70 deg (docs/benchmarks.md); the planner's map smooths faces, so the margin is wide.
    # The conservatism calibration fitted 25 deg and was backed off (planning success,
    # ``CALIBRATION_PROVENANCE``).
    face_slope_deg: float = 35.0
    # Drive
    drive_speed_nominal_mps: float = 0.10
    drive_speed_max_mps: float = 0.20
    turn_rate_rad_s: float = 0.15
    # Mobility modes
    active_suspension_threshold_m: float = 0.10
    active_suspension_cost_weight: float = 5.0
    # Sensors
    lidar: LidarSpec = field(default_factory=LidarSpec)
    survey: SurveyScannerSpec = field(default_factory=SurveyScannerSpec)
    imu: ImuSpec = field(default_factory=ImuSpec)
    # Motors
    drive_motor: MotorSpec = field(default_factory=lambda: MotorSpec(0.30, 0.030, 160.0))
    limb_motor: MotorSpec = field(default_factory=lambda: MotorSpec(0.25, 0.040, 200.0))
    steering_motor: MotorSpec = field(default_factory=lambda: MotorSpec(0.50, 0.020, 100.0))
    thermal: ThermalSpec = field(default_factory=ThermalSpec)
    hotel_load_w: float = 880.0
    tip_over_limit_rad: float = math.radians(35.0)
    # Limb mass split (kg), summing to limb_mass_kg: hip bracket, upper link, lower link,
    # ankle, steering fork (with the hub), wheel. The force sensor sits at the steering
    # joint, between the ankle and the fork.
    limb_link_masses_kg: tuple[float, ...] = (1.0, 2.5, 2.5, 0.5, 2.0, 3.5)
    # Actuator saturation (joint side): torque (N m) and speed (rad/s) limits.
    limb_torque_limit_nm: float = 600.0
    steer_torque_limit_nm: float = 40.0
    wheel_torque_limit_nm: float = 50.0
    limb_speed_limit_rad_s: float = 1.0
    steer_speed_limit_rad_s: float = 1.5
    wheel_speed_limit_rad_s: float = 2.0
    # Steering range (rad, +-): beyond 90 deg so arcs and turn-on-the-spot angles fit.
    steer_limit_rad: float = 1.9
    # Wheel-terrain Coulomb friction coefficient (salt crust).
    wheel_friction: float = 0.9
    # Planning: steepest chassis tilt (roll or pitch plane angle) a settled pose may have,
    # kept well inside the tip-over limit.
    planning_max_tilt_rad: float = math.radians(25.0)
    # Tyre compliance (vertical contact spring and damper of each wheel).
    tire_stiffness_n_m: float = 2.5e4
    tire_damping_n_s_m: float = 2.0e3

    @property
    def total_mass_kg(self) -> float:
        return self.chassis_mass_kg + 4 * self.limb_mass_kg

    @property
    def footprint_array(self) -> np.ndarray:
        """Wheel contact (x, y) in R, shape (4, 2), metres."""
        return np.asarray(self.footprint_m, dtype=float)

    @property
    def hip_array(self) -> np.ndarray:
        """Hip mounts in R, shape (4, 3), metres."""
        return np.asarray(self.hip_mounts_m, dtype=float)

    @property
    def wheel_diameter_m(self) -> float:
        return 2.0 * self.wheel_radius_m

    @property
    def mass_below_force_sensor_kg(self) -> float:
        """Mass hanging below each steering-joint force sensor: fork, hub and wheel (kg)."""
        return float(sum(self.limb_link_masses_kg[4:]))

    @property
    def limb_stroke_m(self) -> float:
        """Vertical contact travel between retraction and extension (m)."""
        return self.contact_z_min_retraction_m - self.contact_z_max_extension_m


DEFAULT_SPEC = RoverSpec()
"""The default rover. Frozen, so safe to share."""

_TUNING_RUNS: tuple[dict[str, object], ...] = (
    {"command": "rover bench conservatism --site 1 --samples 24 --seeds tuning --index 0 "
                "--workers 1 --chunk 3 --no-figures", "site": 1, "index": 0, "site_seed": 1156978567,
     "samples": 24, "code": "8e11738"},
    {"command": "rover bench conservatism --site 2 --samples 24 --seeds tuning --index 0 "
                "--workers 1 --chunk 3 --no-figures", "site": 2, "index": 0, "site_seed": 477065658,
     "samples": 24, "code": "8e11738"},
)
"""The tuning runs the calibration read (2026-12-25 11:40-11:59 UTC, load 2.7-7.1): seed
``index`` of the stream ``bench conservatism/site<N>``, tuning kind."""
_FIT: dict[str, object] = {
    "command": "rover bench conservatism-calibrate --runs <site1 tuning0> <site2 tuning0> --purpose fit",
    "fit_commit": "52aee39", "date_utc": "2026-12-25", "rule": "docs/conservatism.md, Calibration",
    "tuning_runs": _TUNING_RUNS,
    "tuning_result": {"before": {"FA": 28, "FR": 3, "fr_rate": 0.0938},
                      "after": {"FA": 18, "FR": 4, "fr_rate": 0.125}},
    "evaluation_result": {"runs": "bench conservatism/site{1,2} evaluation index 1, 60 drives",
                          "before": {"FA": 17, "FR": 1}, "after": {"FA": 13, "FR": 1},
                          "after_hub_only": {"FA": 16, "FR": 1}},
}
_BACKED_OFF = ("planning success on evaluation seeds (scripts/plan_success_hub.py --sites 1,2 --goals 8 "
               "--index 1, plan_budget motions, 2026-12-25): 16/16 before, 10/16 with all three fitted "
               "values, 14/16 with the hub test alone: more than the 5 points allowed, so every value "
               "went back to the one before (docs/conservatism.md, Calibration)")
CALIBRATION_PROVENANCE: dict[str, dict[str, object]] = {
    "hub_clearance_m": {"value": -math.inf, "before": -math.inf, "fitted": 0.0, "backed_off": _BACKED_OFF, **_FIT},
    "face_slope_deg": {"value": 35.0, "before": 35.0, "fitted": 25.0, "backed_off": _BACKED_OFF, **_FIT},
    "step_climb_active_m": {"value": 0.15, "before": 0.15, "fitted": 0.125, "backed_off": _BACKED_OFF, **_FIT},
}
"""Where each calibrated ``RoverSpec`` default comes from: its value, the one before, the one
fitted (and why it was backed off, if it was), the tuning runs, the fit's command, commit,
date and rule, and the tuning and evaluation numbers (false accepts / rejects)."""
