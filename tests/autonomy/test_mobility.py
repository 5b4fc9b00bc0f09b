"""MobilityController without a simulator: wheel kinematics, eq. (1) terms, limb lookup."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.limb_kinematics import LimbLookupTable, contact_heights_m
from server.autonomy.mobility import MobilityController, quasi_static_loads, wheel_kinematics
from server.autonomy.path import Mode
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC

TABLE = LimbLookupTable.build(SPEC)
CARRIED_N = (SPEC.total_mass_kg - 4 * SPEC.mass_below_force_sensor_kg) * 9.81


def frame(t: float = 0.0, loads: tuple[float, ...] = (CARRIED_N / 4,) * 4, roll: float = 0.0,
          contact_z: tuple[float, ...] = (SPEC.contact_z_nominal_m,) * 4,
          steer: tuple[float, ...] = (0.0,) * 4) -> SensorFrame:
    q = np.zeros((4, 5))
    q[:, :3] = TABLE.angles(np.asarray(contact_z))
    q[:, 3] = steer
    w = np.zeros((4, 6))
    w[:, 2] = loads
    g = 9.81
    accel = np.array([0.0, g * math.sin(roll), g * math.cos(roll)])
    return SensorFrame(t_s=t, joint_positions_rad=q, wheel_wrenches_rover=w, accel_m_s2=accel)


@settings(max_examples=50, deadline=None)
@given(vx=st.floats(-0.2, 0.2), wz=st.floats(-0.15, 0.15))
def test_wheels_share_one_instantaneous_centre(vx: float, wz: float) -> None:
    angle, speed = wheel_kinematics(SPEC, vx, wz)
    xy = SPEC.footprint_array
    # Each wheel's velocity equals the rigid-body velocity at its contact.
    vel = speed[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    rigid = np.stack([vx - wz * xy[:, 1], wz * xy[:, 0]], axis=1)
    assert np.allclose(vel, rigid, atol=1e-12)


def test_turn_on_the_spot_straight_and_arc() -> None:
    angle, speed = wheel_kinematics(SPEC, 0.0, 0.15)
    # Tangential: every wheel perpendicular to its radius, same speed.
    assert np.allclose(np.abs(np.cos(angle - np.arctan2(SPEC.footprint_array[:, 1], SPEC.footprint_array[:, 0]))), 0.0, atol=1e-12)
    assert np.allclose(speed, speed[0])
    ctrl = MobilityController(SPEC)
    cmd = ctrl.update(frame(steer=(0.0,) * 4), 0.1, 0.0, Mode.PASSIVE, dt=0.05)
    assert np.allclose(cmd.steer_angles_rad, 0.0) and np.allclose(cmd.wheel_speeds_rad_s, 0.1 / SPEC.wheel_radius_m)
    # Arc to the left: the outer (right) wheels drive faster; steering waits for the wheels.
    cmd = ctrl.update(frame(), 0.1, 0.1, Mode.PASSIVE, dt=0.05)
    assert cmd.steer_angles_rad[0] > 0 and cmd.steer_angles_rad[3] < 0
    steer_now = tuple(cmd.steer_angles_rad)
    cmd = ctrl.update(frame(steer=steer_now), 0.1, 0.1, Mode.PASSIVE, dt=0.05)
    assert cmd.wheel_speeds_rad_s[1] > cmd.wheel_speeds_rad_s[0]


def test_quasi_static_loads_balance_the_weight() -> None:
    xy = SPEC.footprint_array + np.array([0.05, -0.02])
    f = quasi_static_loads(xy, 1000.0)
    assert f.sum() == pytest.approx(1000.0)
    assert f @ xy[:, 0] == pytest.approx(0.0, abs=1e-9) and f @ xy[:, 1] == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(quasi_static_loads(SPEC.footprint_array, 1000.0), 250.0)


def test_eq1_terms_have_the_right_signs() -> None:
    ctrl = MobilityController(SPEC)
    share = CARRIED_N / 4
    # Force term: an overloaded wheel (and its diagonal) retracts, the others extend.
    vz = ctrl.suspension_velocity(frame(loads=(share + 200, share - 200, share + 200, share - 200)), 0.0, 0.0,
                                  np.full(4, SPEC.contact_z_nominal_m))
    assert vz[0] > 0 and vz[2] > 0 and vz[1] < 0 and vz[3] < 0
    assert vz[0] == pytest.approx(ctrl.config.k_f * 200)
    # Attitude term: left side up (roll > 0) -> left limbs retract, right ones extend.
    vz = ctrl.suspension_velocity(frame(), math.radians(3.0), 0.0, np.full(4, SPEC.contact_z_nominal_m))
    assert vz[0] > 0 and vz[3] > 0 and vz[1] < 0 and vz[2] < 0
    # Nose down (pitch > 0) -> front limbs extend.
    vz = ctrl.suspension_velocity(frame(), 0.0, math.radians(3.0), np.full(4, SPEC.contact_z_nominal_m))
    assert vz[0] < 0 and vz[1] < 0 and vz[2] > 0 and vz[3] > 0
    # Stroke centring: all limbs retracted -> move the contacts down together.
    vz = ctrl.suspension_velocity(frame(), 0.0, 0.0, np.full(4, -0.55))
    assert np.all(vz < 0) and np.allclose(vz, vz[0])
    # Planned body height 0.1 m below the current one -> contacts move up together.
    vz = ctrl.suspension_velocity(frame(), 0.0, 0.0, np.full(4, -0.75), body_shift_m=0.1)
    assert vz[0] == pytest.approx(ctrl.config.k_l * 0.1)


def test_active_mode_moves_limbs_through_the_lookup_table() -> None:
    ctrl = MobilityController(SPEC)
    share = CARRIED_N / 4
    f = frame(loads=(share + 300, share, share, share))
    cmd = ctrl.update(f, 0.0, 0.0, Mode.ACTIVE, dt=0.05)
    assert cmd.limb_positions_rad is not None and cmd.limb_velocities_rad_s is not None
    z_cmd = contact_heights_m(SPEC, cmd.limb_positions_rad)
    assert z_cmd[0] > SPEC.contact_z_nominal_m  # limb 1 retracting
    assert np.allclose(cmd.limb_velocities_rad_s, TABLE.joint_rates(z_cmd, ctrl.last_vz_mps))
    # Passive: limbs locked where they are.
    cmd = MobilityController(SPEC).update(f, 0.1, 0.0, "passive", dt=0.05)
    assert np.allclose(contact_heights_m(SPEC, cmd.limb_positions_rad), SPEC.contact_z_nominal_m)


def test_bad_inputs() -> None:
    ctrl = MobilityController(SPEC)
    with pytest.raises(InvalidInput):
        ctrl.update(frame(), float("nan"), 0.0, Mode.ACTIVE)
    with pytest.raises(InvalidInput):
        ctrl.update(frame(), 0.1, 0.0, Mode.ACTIVE, body_z_window=(1.0, 0.5))
    with pytest.raises(ValueError):
        ctrl.update(frame(), 0.1, 0.0, "walking")


@settings(max_examples=80, deadline=None)
@given(now=st.lists(st.floats(-SPEC.steer_limit_rad, SPEC.steer_limit_rad), min_size=4, max_size=4),
       vx=st.floats(-0.2, 0.2), wz=st.floats(-0.15, 0.15))
def test_steering_targets_stay_inside_the_steering_range(now: list[float], vx: float, wz: float) -> None:
    # Seen in a site-1 mission: wheels left at the -1.9 rad stop after a turn on the spot were
    # sent to -170 deg (nearer than +10 deg) for the next drive, never got there, and the
    # controller held every wheel still waiting for them. Targets must be reachable.
    if abs(vx) < 1e-3 and abs(wz) < 1e-3:
        return
    ctrl = MobilityController(SPEC)
    cmd = ctrl.update(frame(steer=tuple(now)), vx, wz, Mode.PASSIVE, dt=0.05)
    assert np.all(np.abs(cmd.steer_angles_rad) <= SPEC.steer_limit_rad + 1e-9)
    # Same wheel motion either way: the wheel's rolling direction matches the twist.
    angle, speed = wheel_kinematics(SPEC, vx, wz)
    fwd = np.stack([np.cos(angle), np.sin(angle)], 1) * speed[:, None]
    got = np.stack([np.cos(cmd.steer_angles_rad), np.sin(cmd.steer_angles_rad)], 1)
    assert np.all(np.sum(fwd * got, axis=1) * np.sign(cmd.wheel_speeds_rad_s + 1e-12) >= -1e-9) or \
        np.all(cmd.wheel_speeds_rad_s == 0.0)


def test_a_wheel_at_its_steering_stop_drives_off_after_a_turn_on_the_spot() -> None:
    ctrl = MobilityController(SPEC)
    stop = SPEC.steer_limit_rad
    f = frame(steer=(-0.88, -stop, stop, 0.88))  # where the turn on the spot left them
    for k in range(40):  # the steering reaches its targets; the wheels must then turn
        cmd = ctrl.update(f, 0.1, 0.03, Mode.PASSIVE, dt=0.05)
        # The joints follow their targets but stop at the steering range, as the real ones do.
        f = frame(t=0.05 * (k + 1), steer=tuple(np.clip(cmd.steer_angles_rad, -stop, stop)))
    assert np.all(np.abs(cmd.wheel_speeds_rad_s) > 0.5 * 0.1 / SPEC.wheel_radius_m)
