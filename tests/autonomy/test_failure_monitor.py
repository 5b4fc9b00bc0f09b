"""FailureMonitor on synthetic sensor streams: each kind fires, once, and only when it should."""

import math

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.failure_monitor import PAPER_CLASS, FailureKind, FailureMonitor
from server.autonomy.limb_kinematics import LimbLookupTable
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.transforms import Pose

DT = 0.05
NOMINAL_Q = LimbLookupTable.build(SPEC).nominal_angles(SPEC)


def frame(t: float, drive_a: float = 1.0, steer_nm: float = 0.0, load_n: float = 240.0,
          gyro: tuple[float, float, float] = (0.0, 0.0, 0.0), temp_c: float = 40.0,
          limb_q: np.ndarray | None = None, load_1: float | None = None) -> SensorFrame:
    q = np.zeros((4, 5))
    q[:, :3] = NOMINAL_Q if limb_q is None else limb_q
    cur = np.zeros((4, 5))
    cur[:, 4] = drive_a
    tau = np.zeros((4, 5))
    tau[:, 3] = steer_nm
    w = np.zeros((4, 6))
    w[:, 2] = load_n
    if load_1 is not None:
        w[0, 2] = load_1
    return SensorFrame(t_s=t, joint_positions_rad=q, joint_torques_nm=tau, motor_currents_a=cur,
                       winding_temps_c=np.full((4, 5), temp_c), wheel_wrenches_rover=w,
                       gyro_rad_s=np.asarray(gyro, float), accel_m_s2=np.array([0.0, 0.0, 9.81]))


def run(mon: FailureMonitor, frames: list[SensorFrame], poses: list[Pose] | None = None,
        vx: float | None = 0.1) -> list[str]:
    kinds = []
    for k, f in enumerate(frames):
        pose = poses[k] if poses is not None else Pose(1.0, 2.0, 0.75)
        kinds += [e.kind.value for e in mon.update(f, pose, commanded_vx_mps=vx)]
    return kinds


def test_hub_snag_needs_current_stall_and_steering_torque() -> None:
    frames = [frame(k * DT, drive_a=12.0, steer_nm=10.0) for k in range(100)]
    mon = FailureMonitor(SPEC)
    kinds = run(mon, frames)
    assert kinds == ["hub_snag"]
    ev = mon.events[0]
    assert ev.t_s == pytest.approx(2.7, abs=0.1) and (ev.x, ev.y) == (1.0, 2.0)
    assert "steering torque" in ev.detail and PAPER_CLASS[ev.kind] == "hub snag"
    # The same stall without steering torque: stuck on a face or overhang.
    assert run(FailureMonitor(SPEC), [frame(k * DT, drive_a=12.0) for k in range(100)]) == ["overhang_stuck"]
    # Moving: nothing.
    poses = [Pose(1.0 + 0.1 * k * DT, 2.0, 0.75) for k in range(100)]
    assert run(FailureMonitor(SPEC), frames, poses) == []


def test_no_progress_without_high_current() -> None:
    frames = [frame(k * DT) for k in range(300)]
    assert run(FailureMonitor(SPEC), frames) == ["no_progress"]
    assert run(FailureMonitor(SPEC), frames, vx=0.0) == []


def test_collapse_is_a_sudden_load_loss_with_body_rotation() -> None:
    # Limb 1 (front left, +x +y) breaks through: the body rolls left-down (-roll) and
    # pitches nose-down (+pitch), so its corner sinks 0.072 m + 0.022 m in 0.4 s.
    frames = [frame(k * DT) for k in range(40)]
    frames += [frame((40 + k) * DT, load_1=10.0, gyro=(-0.4, 0.1, 0.0)) for k in range(8)]
    mon = FailureMonitor(SPEC)
    assert run(mon, frames, vx=0.1) == ["collapse"]
    assert "limb 1" in mon.events[0].detail and "sank" in mon.events[0].detail
    # The same signals while commanded to stand still (planning; the stance settling at
    # the start gave false collapses) are not judged.
    assert run(FailureMonitor(SPEC), frames, vx=0.0) == []
    # The same fast unloading while that corner rises (the locked stance rocking onto its
    # other diagonal, the wheel lifting off) is not a collapse.
    lift = [frame(k * DT) for k in range(40)]
    lift += [frame((40 + k) * DT, load_1=10.0, gyro=(0.4, -0.1, 0.0)) for k in range(8)]
    assert run(FailureMonitor(SPEC), lift, vx=0.1) == []
    # A 3.5 cm dip of the unloaded corner (rough ground, the stance settling at the start:
    # seen as false collapses on sites 2 and 3) is below the 5 cm sink threshold.
    dip = [frame(k * DT) for k in range(40)]
    dip += [frame((40 + k) * DT, load_1=10.0, gyro=(-0.4, 0.1, 0.0)) for k in range(3)]
    dip += [frame((43 + k) * DT, load_1=10.0) for k in range(40)]
    assert run(FailureMonitor(SPEC), dip, vx=0.1) == []
    # A slow unloading with a still body (a wheel lifting off a nodule) is not a collapse.
    slow = [frame(k * DT, load_1=max(240.0 - 4.0 * k, 0.0)) for k in range(80)]
    assert run(FailureMonitor(SPEC), slow, vx=0.0) == []


def test_overheating_tip_over_saturation_and_latching() -> None:
    hot = [frame(k * DT, temp_c=SPEC.thermal.limit_c + 1.0) for k in range(50)]
    mon = FailureMonitor(SPEC)
    assert run(mon, hot, vx=0.0) == ["overheating"]  # once, not every frame
    assert "winding" in mon.events[0].detail
    tilted = Pose.from_xyz_rpy(0.0, 0.0, 0.75, math.radians(40.0), 0.0, 0.0)
    assert run(FailureMonitor(SPEC), [frame(0.0)], [tilted], vx=0.0) == ["tip_over"]
    table = LimbLookupTable.build(SPEC)
    q = table.angles(np.array([SPEC.contact_z_min_retraction_m, -0.75, -0.75, -0.75]))
    sat = [frame(k * DT, limb_q=q) for k in range(40)]
    assert run(FailureMonitor(SPEC), sat, vx=0.0) == ["limb_saturation"]
    mon = FailureMonitor(SPEC)
    kinds = [e.kind for f in sat for e in mon.update(f, Pose(0, 0, 0), mode="passive")]
    assert kinds == []
    assert {k.value for k in FailureKind} == {
        "hub_snag", "overhang_stuck", "collapse", "overheating", "tip_over", "limb_saturation", "no_progress"}


def test_rearms_after_the_condition_clears_and_rejects_bad_time() -> None:
    mon = FailureMonitor(SPEC)
    hot = SPEC.thermal.limit_c + 5.0
    seq = [frame(k * DT, temp_c=hot) for k in range(10)]
    seq += [frame((10 + k) * DT) for k in range(120)]
    seq += [frame((130 + k) * DT, temp_c=hot) for k in range(10)]
    assert run(mon, seq, vx=0.0) == ["overheating", "overheating"]
    with pytest.raises(InvalidInput):
        mon.update(frame(float("nan")), Pose(0, 0, 0))


def test_reset_rearms_but_keeps_the_event_log() -> None:
    mon = FailureMonitor(SPEC)
    hot = [frame(k * DT, temp_c=SPEC.thermal.limit_c + 1.0) for k in range(5)]
    assert run(mon, hot, vx=0.0) == ["overheating"]
    mon.reset()
    assert run(mon, hot, vx=0.0) == ["overheating"]
    assert len(mon.events) == 2


def test_a_collapse_needs_the_wheel_below_the_map_when_the_map_is_known() -> None:
    frames = [frame(k * DT) for k in range(40)]
    frames += [frame((40 + k) * DT, load_1=10.0, gyro=(-0.4, 0.1, 0.0)) for k in range(8)]
    pose = Pose(1.0, 2.0, 0.75)
    # Where the wheels are by odometry + encoders (flat stance): the map says the same
    # (a crest the map holds, the wheel rolling down it) -> terrain, not a collapse.
    mon = FailureMonitor(SPEC)
    contact_z = 0.75 + SPEC.contact_z_nominal_m
    on_map = np.full(4, contact_z)
    kinds = [e.kind.value for f in frames
             for e in mon.update(f, pose, commanded_vx_mps=0.1, mapped_contact_z=on_map)]
    assert kinds == []
    # The map puts the ground 10 cm higher than the wheels are: a hole the map lacks.
    mon = FailureMonitor(SPEC)
    kinds = [e.kind.value for f in frames
             for e in mon.update(f, pose, commanded_vx_mps=0.1, mapped_contact_z=on_map + 0.10)]
    assert kinds == ["collapse"]


def test_each_stall_names_its_offending_wheel() -> None:
    # Hub snag: the limb whose steering joint carries the largest yaw torque (limb 3).
    frames = []
    for k in range(100):
        f = frame(k * DT, drive_a=12.0, steer_nm=2.0)
        f.joint_torques_nm[2, 3] = 14.0
        f.motor_currents_a[0, 4] = 13.0  # the highest current is elsewhere
        frames.append(f)
    mon = FailureMonitor(SPEC)
    assert run(mon, frames) == ["hub_snag"]
    assert mon.events[0].wheel == 2 and mon.events[0].to_dict()["wheel"] == 2
    # Stuck without steering torque: the limb with the highest drive current (limb 2).
    frames = []
    for k in range(100):
        f = frame(k * DT, drive_a=11.0)
        f.motor_currents_a[1, 4] = 13.0
        frames.append(f)
    mon = FailureMonitor(SPEC)
    assert run(mon, frames) == ["overhang_stuck"]
    assert mon.events[0].wheel == 1
