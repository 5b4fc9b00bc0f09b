"""The mobility controller of paper III-A: body twist -> limb, steering and wheel commands.

Passive mode: limbs locked; each wheel is steered and driven so the body follows the twist
(vx forward, wz yaw rate) about its instantaneous centre of rotation (straight, arcs, turn
on the spot). Active mode adds the actively articulated suspension of eq. (1), per limb in
the gravity-aligned frame RCGA:

    v_z = k_f (f_ref - f_meas) + k_o o_RP + k_l l_err

with f the vertical force the limb end-point applies to the terrain (negative when it
carries load; the 6-axis sensors at the steering joints give the load on the chassis, the
opposite), f_ref the quasi-static share of the weight from the contact geometry, o_RP the
end-point deflections that level roll and pitch, and l_err the common shift that centres
the limbs in their stroke (or tracks the planned body-height window). The vertical
end-point velocities become joint rates through the pre-generated planar lookup table
(server/autonomy/limb_kinematics.py). v_z > 0 raises a contact relative to the chassis.
Frames: R (x forward, y left, z up) and RCGA; units m, s, rad, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from server.autonomy.attitude import AttitudeFilter, rcga_from_rover
from server.autonomy.errors import InvalidInput
from server.autonomy.limb_kinematics import LimbLookupTable, contact_heights_m
from server.autonomy.path import Mode
from server.autonomy.rover_io import JointCommand, SensorFrame
from server.autonomy.rover_spec import RoverSpec

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class ControllerConfig:
    """Gains and limits of the mobility controller.

    Attributes:
        k_f: Force gain (m/s per N), eq. (1).
        k_o: Attitude gain (1/s), eq. (1).
        k_l: Stroke-centring / body-height gain (1/s), eq. (1).
        vz_max_mps: Limit on each end-point's vertical speed (m/s).
        stroke_margin_m: Targets stay this far inside the saturation limits (m).
        windup_m: Largest lead of the integrated target over the measured height (m).
        steer_slow_rad: Wheels slow down as their steering error grows towards this (rad),
            to ``steer_min_scale`` of their speed; all stop while any error exceeds twice it.
        steer_min_scale: Least speed fraction while a wheel is still steering (a wheel held
            against a face may not be able to steer at all; it must keep driving).
        attitude_time_constant_s: Complementary-filter time constant (s).
        obstacle_resistance_n: Horizontal resistance against a wheel's rolling direction
            above which it counts as blocked by a face (N); below it is the normal fight
            between velocity-controlled wheels.
        obstacle_unload_n: Resistance beyond ``obstacle_resistance_n`` at which a blocked
            wheel's weight share is halved (N). The shares move through the free warp mode
            (``quasi_static_loads``), so the force term lifts the blocked wheel up the face.
        min_load_fraction: Floor of each reference load, as a fraction of an equal share.
        blocked_speed_scale: Speed fraction of a blocked wheel (active mode).
    """

    k_f: float = 1.0e-4
    k_o: float = 5.0
    k_l: float = 0.6
    vz_max_mps: float = 0.15
    stroke_margin_m: float = 0.02
    windup_m: float = 0.04
    steer_slow_rad: float = 0.35
    steer_min_scale: float = 0.3
    attitude_time_constant_s: float = 1.0
    obstacle_resistance_n: float = 250.0
    obstacle_unload_n: float = 150.0
    min_load_fraction: float = 0.1
    blocked_speed_scale: float = 0.7


def wheel_kinematics(spec: RoverSpec, vx_mps: float, wz_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Steering angle (rad) and ground speed (m/s) of each wheel for a body twist.

    Each contact at (x, y) in R moves at (vx - wz y, wz x); the wheel is steered along that
    velocity (all wheels then share the instantaneous centre of rotation).
    """
    xy = spec.footprint_array
    vel = np.stack([vx_mps - wz_rad_s * xy[:, 1], wz_rad_s * xy[:, 0]], axis=1)
    return np.arctan2(vel[:, 1], vel[:, 0]), np.linalg.norm(vel, axis=1)


def quasi_static_loads(contacts_xy: np.ndarray, weight_n: float,
                       weights: np.ndarray | None = None) -> np.ndarray:
    """Vertical loads (N) of four contacts carrying ``weight_n`` with the CoM at the origin.

    Statics fix the total and the two moments; the fourth (warp) mode is chosen by a
    weighted minimum norm, so a wheel with a small weight carries less.

    Args:
        contacts_xy: (4, 2) horizontal contact positions relative to the CoM (m).
        weight_n: Total weight carried (N).
        weights: (4,) positive weights (default all 1).
    """
    xy = np.asarray(contacts_xy, dtype=float)
    a = np.vstack([np.ones(4), xy[:, 0], xy[:, 1]])
    w = np.ones(4) if weights is None else np.asarray(weights, dtype=float)
    b = np.array([weight_n, 0.0, 0.0])
    aw = a * w
    return aw.T @ np.linalg.solve(aw @ a.T, b)


class MobilityController:
    """Turns body twists into joint commands (paper III-A).

    Args:
        spec: Rover geometry, limits and masses.
        config: Gains and limits.
    """

    def __init__(self, spec: RoverSpec, config: ControllerConfig | None = None) -> None:
        self.spec = spec
        self.config = config or ControllerConfig()
        self.table = LimbLookupTable.build(spec)
        self.attitude = AttitudeFilter(self.config.attitude_time_constant_s)
        self.carried_weight_n = (spec.total_mass_kg - 4 * spec.mass_below_force_sensor_kg) * GRAVITY_M_S2
        self._steer = np.zeros(4)
        self._z_target: np.ndarray | None = None
        self._last_t: float | None = None
        self.last_vz_mps = np.zeros(4)
        self.last_f_ref_n = np.zeros(4)
        self.last_resist_n = np.zeros(4)
        self._last_speed = np.zeros(4)
        self._drive_sign = np.zeros(4)

    def reset(self) -> None:
        """Forget the integrated limb targets and attitude (e.g. after a recovery)."""
        self._z_target = None
        self._last_t = None
        self.attitude = AttitudeFilter(self.config.attitude_time_constant_s)

    def update(self, frame: SensorFrame, vx_mps: float, wz_rad_s: float, mode: Mode | str,
               body_z_window: tuple[float, float] | None = None, dt: float | None = None,
               body_z_m: float | None = None) -> JointCommand:
        """One control step.

        Args:
            frame: Newest sensor frame.
            vx_mps: Forward body speed (m/s).
            wz_rad_s: Yaw rate (rad/s).
            mode: PASSIVE (limbs locked) or ACTIVE (eq. (1) suspension).
            body_z_window: (min, max) safe chassis height in G (m), as on the planned path.
                Tracked only when ``body_z_m`` is given; otherwise (and when None) the limbs
                are centred in their stroke.
            dt: Step length (s); None uses the time since the previous frame.
            body_z_m: Current chassis height in G (m), e.g. odometry z.

        Returns:
            The joint command.

        Raises:
            InvalidInput: Non-finite twist, a bad window or an unknown mode.
        """
        if not (math.isfinite(vx_mps) and math.isfinite(wz_rad_s)):
            raise InvalidInput(f"twist must be finite, got vx={vx_mps}, wz={wz_rad_s}")
        mode = Mode(mode)
        if body_z_window is not None and not body_z_window[0] <= body_z_window[1]:
            raise InvalidInput(f"body_z_window must be (min, max) with min <= max, got {body_z_window}")
        if dt is None:
            dt = 0.0 if self._last_t is None else frame.t_s - self._last_t
        self._last_t = frame.t_s
        roll, pitch = self.attitude.update(frame.gyro_rad_s, frame.accel_m_s2, dt)
        steer, wheel = self._wheels(frame, vx_mps, wz_rad_s)
        z_meas = contact_heights_m(self.spec, frame.joint_positions_rad[:, :3])
        if self._z_target is None:
            self._z_target = z_meas.copy()
        if mode is Mode.PASSIVE:
            vz = np.zeros(4)
            self.last_resist_n = np.zeros(4)
        else:
            shift = None
            if body_z_window is not None and body_z_m is not None:
                shift = body_z_m - 0.5 * (body_z_window[0] + body_z_window[1])
            vz = self.suspension_velocity(frame, roll, pitch, z_meas, shift)
            self._z_target = self._z_target + vz * dt
            lo = self.spec.contact_z_max_extension_m + self.config.stroke_margin_m
            hi = self.spec.contact_z_min_retraction_m - self.config.stroke_margin_m
            w = self.config.windup_m
            self._z_target = np.clip(np.clip(self._z_target, z_meas - w, z_meas + w), lo, hi)
        self.last_vz_mps = vz
        q = self.table.angles(self._z_target)
        qd = self.table.joint_rates(self._z_target, vz)
        return JointCommand(steer_angles_rad=steer, wheel_speeds_rad_s=wheel,
                            limb_velocities_rad_s=qd, limb_positions_rad=q)

    def suspension_velocity(self, frame: SensorFrame, roll: float, pitch: float, z_meas: np.ndarray,
                            body_shift_m: float | None = None) -> np.ndarray:
        """Eq. (1): the (4,) vertical end-point velocities in RCGA (m/s, + raises the contact).

        Args:
            frame: Sensor frame (steering-joint wrenches).
            roll, pitch: Attitude estimate (rad).
            z_meas: (4,) contact heights in R from the encoders (m).
            body_shift_m: How far the chassis should come down (m) to reach the planned
                height; None centres the limbs in their stroke.
        """
        cfg, spec = self.config, self.spec
        rot = rcga_from_rover(roll, pitch)
        load_r = frame.wheel_wrenches_rover[:, :3]
        load_z = (rot @ load_r.T).T[:, 2]
        xy = spec.footprint_array
        contacts_rcga = (rot @ np.column_stack([xy, z_meas]).T).T
        # Horizontal resistance against the direction each wheel rolls (obstacle in front).
        heading = np.stack([np.cos(self._steer), np.sin(self._steer)], axis=1)
        resist = -np.sum(load_r[:, :2] * heading, axis=1) * self._drive_sign
        self.last_resist_n = resist
        excess = np.maximum(0.0, resist - cfg.obstacle_resistance_n)
        weights = 1.0 / (1.0 + (excess / cfg.obstacle_unload_n) ** 2)
        f_ref_load = quasi_static_loads(contacts_rcga[:, :2], self.carried_weight_n, weights)
        f_ref_load = np.maximum(f_ref_load, cfg.min_load_fraction * self.carried_weight_n / 4.0)
        self.last_f_ref_n = f_ref_load
        f_ref, f_meas = -f_ref_load, -load_z
        o_rp = xy[:, 1] * math.tan(roll) - xy[:, 0] * math.tan(pitch)
        up = spec.contact_z_min_retraction_m - z_meas
        down = z_meas - spec.contact_z_max_extension_m
        if body_shift_m is None:
            shift = 0.5 * (float(up.min()) - float(down.min()))
        else:
            shift = float(np.clip(body_shift_m, -down.min(), up.min()))
        l_err = np.full(4, shift)
        vz = cfg.k_f * (f_ref - f_meas) + cfg.k_o * o_rp + cfg.k_l * l_err
        return np.clip(vz, -cfg.vz_max_mps, cfg.vz_max_mps)

    def _wheels(self, frame: SensorFrame, vx_mps: float, wz_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Steering targets (rad) and wheel rates (rad/s); slow while the steering turns."""
        angle, speed = wheel_kinematics(self.spec, vx_mps, wz_rad_s)
        steer_now = frame.joint_positions_rad[:, 3]
        if np.all(speed < 1e-6):
            self._last_speed = np.zeros(4)
            self._drive_sign = np.zeros(4)
            return self._steer.copy(), np.zeros(4)
        # Pick angle or angle +- pi (driving backwards), whichever is nearer the current one
        # and inside the steering range (one of the two always is: the range exceeds 90 deg).
        # An unreachable target would hold the wheels still forever (scale 0 below).
        alt = angle - np.pi * np.sign(angle)
        lim = self.spec.steer_limit_rad
        ok, ok_alt = np.abs(angle) <= lim, np.abs(alt) <= lim
        nearer = np.abs(alt - steer_now) < np.abs(angle - steer_now)
        use_alt = np.where(ok & ok_alt, nearer, ok_alt)
        angle = np.where(use_alt, alt, angle)
        speed = np.where(use_alt, -speed, speed)
        err = np.abs(angle - steer_now)
        scale = np.clip(1.0 - err / self.config.steer_slow_rad, self.config.steer_min_scale, 1.0)
        if np.max(err) > 2.0 * self.config.steer_slow_rad:
            scale[:] = 0.0  # a large re-steer (e.g. to turn on the spot): wait for it
        # A wheel blocked by a face climbs it as fast as its rim turns; slow it so the
        # suspension keeps the body level while it climbs.
        blocked = self.last_resist_n > self.config.obstacle_resistance_n
        scale = np.where(blocked, scale * self.config.blocked_speed_scale, scale)
        self._steer = angle
        self._drive_sign = np.sign(speed)
        self._last_speed = speed * scale
        return angle, speed * scale / self.spec.wheel_radius_m
