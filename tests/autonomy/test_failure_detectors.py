"""Each failure detector alone, on synthetic observations (the monitor's latching aside)."""

import math

import numpy as np
import pytest

from server.autonomy.failure_detectors import (
    DETECTORS,
    CollapseDetector,
    DriveHistory,
    Finding,
    LimbSaturationDetector,
    NoProgressDetector,
    Observation,
    OverheatingDetector,
    StuckDetector,
    TipOverDetector,
)
from server.autonomy.failure_types import FailureKind, MonitorConfig
from server.autonomy.limb_kinematics import LimbLookupTable, contact_heights_m
from server.autonomy.path import Mode
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.transforms import Pose

DT = 0.05
CFG = MonitorConfig()
TABLE = LimbLookupTable.build(SPEC)
NOMINAL_Q = TABLE.nominal_angles(SPEC)


def frame(t: float, drive_a: float = 1.0, steer_nm: float = 0.0, load_n: float = 240.0,
          gyro: tuple[float, float, float] = (0.0, 0.0, 0.0), temp_c: float = 40.0,
          limb_q: np.ndarray | None = None, load_1: float | None = None) -> SensorFrame:
    q = np.zeros((4, 5))
    q[:, :3] = NOMINAL_Q if limb_q is None else limb_q
    cur, tau, w = np.zeros((4, 5)), np.zeros((4, 5)), np.zeros((4, 6))
    cur[:, 4], tau[:, 3], w[:, 2] = drive_a, steer_nm, load_n
    if load_1 is not None:
        w[0, 2] = load_1
    return SensorFrame(t_s=t, joint_positions_rad=q, joint_torques_nm=tau, motor_currents_a=cur,
                       winding_temps_c=np.full((4, 5), temp_c), wheel_wrenches_rover=w,
                       gyro_rad_s=np.asarray(gyro, float), accel_m_s2=np.array([0.0, 0.0, 9.81]))


class Feed:
    """Builds Observations the way the monitor does, for one detector under test."""

    def __init__(self) -> None:
        self.history = DriveHistory(CFG.stall_window_s)

    def obs(self, f: SensorFrame, pose: Pose | None = None, vx: float = 0.1, wz: float = 0.0,
            mode: Mode | None = None, mapped: np.ndarray | None = None) -> Observation:
        pose = pose or Pose(1.0, 2.0, 0.75)
        roll, pitch, yaw = pose.rpy()
        return Observation(f, pose, roll, pitch, yaw, vx, wz, mode,
                           contact_heights_m(SPEC, f.joint_positions_rad[:, :3]), mapped,
                           self.history.add(f, pose.x, pose.y, yaw))


def findings(det, frames, poses=None, found=None, **kw) -> list[tuple[float, Finding]]:
    feed, out = Feed(), []
    for k, f in enumerate(frames):
        got = det.check(feed.obs(f, None if poses is None else poses[k], **kw), found or {})
        if got is not None:
            out.append((f.t_s, got))
    return out


def test_drive_history_keeps_its_window_and_smooths_each_wheel() -> None:
    hist = DriveHistory(3.0)
    stats = None
    for k in range(100):  # 5 s, turning 0.1 rad/s on the spot, wheel 2 drawing 10 A
        f = frame(k * DT, drive_a=2.0)
        f.motor_currents_a[2, 4] = 10.0
        stats = hist.add(f, 1.0, 2.0, 0.1 * k * DT)
    assert stats is not None
    assert hist.samples[0].t_s == pytest.approx(1.95) and len(hist.samples) == 61
    assert stats.span_s == pytest.approx(3.0) and stats.full
    assert stats.moved_m == pytest.approx(0.7 * 0.3)  # 0.3 rad of yaw, no displacement
    assert stats.mean_drive_a == 10.0 and stats.mean_steer_nm == 0.0
    assert stats.wheel_drive_a == pytest.approx([2.0, 2.0, 10.0, 2.0])


def test_stuck_detector_tells_a_hub_snag_from_a_face() -> None:
    snag = []
    for k in range(100):
        f = frame(k * DT, drive_a=12.0, steer_nm=2.0)
        f.joint_torques_nm[2, 3] = 14.0
        snag.append(f)
    got = findings(StuckDetector(SPEC, CFG), snag)
    # Every frame once the 3 s window is 90 % full (2.7 s): the monitor latches.
    assert got[0][0] == pytest.approx(2.7) and len(got) == 100 - 54
    assert got[0][1].kind is FailureKind.HUB_SNAG and got[0][1].wheel == 2
    assert got[0][1].detail == "drive current 12.0 A, steering torque 14.0 N m, moved 0.00 m in 2.7 s"
    face = [frame(k * DT, drive_a=11.0) for k in range(100)]
    for f in face:
        f.motor_currents_a[1, 4] = 13.0
    got = findings(StuckDetector(SPEC, CFG), face)
    assert {g.kind for _, g in got} == {FailureKind.OVERHANG_STUCK} and got[0][1].wheel == 1
    # High current while moving, or low current while still: not stuck.
    moving = [Pose(1.0 + 0.1 * k * DT, 2.0, 0.75) for k in range(100)]
    assert findings(StuckDetector(SPEC, CFG), snag, moving) == []
    assert findings(StuckDetector(SPEC, CFG), [frame(k * DT) for k in range(100)]) == []
    limit = StuckDetector(SPEC, CFG).drive_current_limit_a
    assert 12.0 >= CFG.drive_current_fraction * limit > 1.0


def test_no_progress_waits_and_yields_to_a_snag() -> None:
    still = [frame(k * DT) for k in range(300)]
    got = findings(NoProgressDetector(SPEC, CFG), still, vx=0.1)
    # Window full at 2.7 s, then no_progress_s = 8 s of stall.
    assert got[0][0] == pytest.approx(10.7) and got[0][1].kind is FailureKind.NO_PROGRESS
    assert got[0][1].detail == "moved 0.00 m of 0.30 m commanded"
    assert findings(NoProgressDetector(SPEC, CFG), still, vx=0.0) == []
    snag = {FailureKind.HUB_SNAG: Finding(FailureKind.HUB_SNAG, "x")}
    assert findings(NoProgressDetector(SPEC, CFG), still, found=snag, vx=0.1) == []
    # Moving at the commanded speed: never stalled.
    moving = [Pose(1.0 + 0.1 * k * DT, 2.0, 0.75) for k in range(300)]
    det = NoProgressDetector(SPEC, CFG)
    assert findings(det, still, moving, vx=0.1) == [] and det.stall_since_s is None


def test_collapse_detector_needs_drop_sink_rate_and_motion() -> None:
    base = [frame(k * DT) for k in range(40)]
    breaks = base + [frame((40 + k) * DT, load_1=10.0, gyro=(-0.4, 0.1, 0.0)) for k in range(8)]
    det = CollapseDetector(SPEC, CFG)
    got = findings(det, breaks, vx=0.1)
    # Found once the corner has sunk 5 cm: after 5 frames (0.1 rad of roll, 0.025 of pitch);
    # the monitor latches the repeats that follow.
    assert {g.kind for _, g in got} == {FailureKind.COLLAPSE} and got[0][1].wheel == 0
    assert got[0][0] == pytest.approx(44 * DT)
    assert got[0][1].detail.startswith("limb 1 load 240 -> 10 N in 0.5 s, then sank")
    assert findings(CollapseDetector(SPEC, CFG), breaks, vx=0.0) == []  # standing still
    lifts = base + [frame((40 + k) * DT, load_1=10.0, gyro=(0.4, -0.1, 0.0)) for k in range(8)]
    assert findings(CollapseDetector(SPEC, CFG), lifts, vx=0.1) == []  # the corner rises
    # With the map: the wheels where the map has the ground is terrain, 10 cm under it is not.
    on_map = np.full(4, 0.75 + SPEC.contact_z_nominal_m)
    assert findings(CollapseDetector(SPEC, CFG), breaks, vx=0.1, mapped=on_map) == []
    assert findings(CollapseDetector(SPEC, CFG), breaks, vx=0.1, mapped=on_map + 0.1)[0] == got[0]


def test_overheating_tip_over_and_saturation_alone() -> None:
    limit = SPEC.thermal.limit_c
    hot = frame(0.0, temp_c=limit)
    hot.winding_temps_c[3, 1] = limit + 2.0
    got = findings(OverheatingDetector(SPEC, CFG), [frame(0.0, temp_c=limit), hot])
    assert len(got) == 1 and got[0][1].wheel == -1
    assert got[0][1].detail.startswith("limb 4 ") and f"{limit + 2:.0f} C > {limit:.0f} C" in got[0][1].detail
    tilt = math.degrees(SPEC.tip_over_limit_rad) + 1.0
    tilted = Pose.from_xyz_rpy(0.0, 0.0, 0.75, 0.0, math.radians(tilt), 0.0)
    got = findings(TipOverDetector(SPEC, CFG), [frame(0.0)], [tilted])
    assert got[0][1].detail == f"roll 0 deg, pitch {tilt:.0f} deg"
    assert findings(TipOverDetector(SPEC, CFG), [frame(0.0)]) == []
    q = TABLE.angles(np.array([-0.75, -0.75, SPEC.contact_z_min_retraction_m, -0.75]))
    sat = [frame(k * DT, limb_q=q) for k in range(40)]
    got = findings(LimbSaturationDetector(SPEC, CFG), sat, mode=Mode.ACTIVE)
    assert got[0][0] == pytest.approx(CFG.saturation_s) and got[0][1].wheel == 2
    assert findings(LimbSaturationDetector(SPEC, CFG), sat, mode=Mode.PASSIVE) == []
    assert findings(LimbSaturationDetector(SPEC, CFG), [frame(k * DT) for k in range(40)]) == []


def test_the_monitor_runs_every_kind_once_in_order() -> None:
    kinds = [k for d in DETECTORS for k in d.kinds]
    assert sorted(kinds) == sorted(FailureKind) and len(kinds) == len(set(kinds))
    assert DETECTORS.index(StuckDetector) < DETECTORS.index(NoProgressDetector)
