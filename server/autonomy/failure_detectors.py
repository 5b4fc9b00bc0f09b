"""The failure checks of the monitor, one small class per condition of paper V.

Each frame the monitor builds one ``Observation`` (the frame, the odometry pose, the
commanded twist, the encoders' wheel-contact heights and the ``StallStats`` of the recent
drive history) and hands it to every ``Detector`` in turn; a detector answers with a
``Finding`` or None. The monitor (``failure_monitor``) then latches the findings into
``FailureEvent``s. Frames: poses are world_from_rover in G, contact heights in R; SI units.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from server.autonomy.failure_types import FailureKind, MonitorConfig
from server.autonomy.path import Mode
from server.autonomy.rover_io import JOINT_NAMES, SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose


@dataclass(frozen=True)
class Finding:
    """A condition a detector sees at this frame; ``wheel`` as in FailureEvent (-1: none)."""

    kind: FailureKind
    detail: str
    wheel: int = -1


@dataclass(frozen=True)
class DriveSample:
    """One frame of the stall history: odometry x, y, yaw (G) and the peak drive signals."""

    t_s: float
    x: float
    y: float
    yaw: float
    drive_a: float  # largest |drive-motor current| of the four wheels (A)
    steer_nm: float  # largest |steering-joint torque| of the four limbs (N m)


@dataclass(frozen=True)
class StallStats:
    """How the rover moved over the stall window, and what its wheels drew.

    Attributes:
        span_s: Time the window covers (s).
        full: The window covers at least 90 % of stall_window_s.
        moved_m: Displacement over the window plus 0.7 m per radian of yaw change (m).
        mean_drive_a: Mean peak drive current over the last second (A).
        mean_steer_nm: Mean peak steering torque over the last second (N m).
        wheel_drive_a: (4,) each wheel's |drive current|, smoothed over ~1 s (A).
        wheel_steer_nm: (4,) each limb's |steering torque|, smoothed over ~1 s (N m).
    """

    span_s: float
    full: bool
    moved_m: float
    mean_drive_a: float
    mean_steer_nm: float
    wheel_drive_a: np.ndarray
    wheel_steer_nm: np.ndarray


class DriveHistory:
    """The last ``window_s`` of DriveSamples and the smoothed per-wheel drive signals."""

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self.samples: deque[DriveSample] = deque()
        self._wheel_a = np.zeros(4)
        self._wheel_nm = np.zeros(4)
        self._wheel_t: float | None = None

    def add(self, frame: SensorFrame, x: float, y: float, yaw: float) -> StallStats:
        """Fold in one frame at odometry (x, y, yaw) and return the window's stats."""
        t = frame.t_s
        cur = np.abs(frame.motor_currents_a[:, 4])
        tau = np.abs(frame.joint_torques_nm[:, 3])
        self.samples.append(DriveSample(t, x, y, yaw, float(np.max(cur)), float(np.max(tau))))
        while self.samples and self.samples[0].t_s < t - self.window_s:
            self.samples.popleft()
        a = 1.0 if self._wheel_t is None else min(max(t - self._wheel_t, 0.0) / 1.0, 1.0)
        self._wheel_t = t
        self._wheel_a += a * (cur - self._wheel_a)
        self._wheel_nm += a * (tau - self._wheel_nm)
        first = self.samples[0]
        span = t - first.t_s
        moved = math.hypot(x - first.x, y - first.y) + \
            0.7 * abs(math.remainder(yaw - first.yaw, 2 * math.pi))
        recent = [s for s in self.samples if s.t_s >= t - 1.0]
        return StallStats(span_s=span, full=span >= 0.9 * self.window_s, moved_m=moved,
                          mean_drive_a=float(np.mean([s.drive_a for s in recent])),
                          mean_steer_nm=float(np.mean([s.steer_nm for s in recent])),
                          wheel_drive_a=self._wheel_a.copy(), wheel_steer_nm=self._wheel_nm.copy())


@dataclass(frozen=True)
class Observation:
    """What the detectors see at one frame.

    Attributes:
        frame: The sensor frame (its t_s is the time).
        pose: Odometry world_from_rover (G).
        roll, pitch, yaw: The pose's angles (rad).
        commanded_vx_mps: Commanded forward speed (m/s).
        commanded_wz_rad_s: Commanded yaw rate (rad/s).
        mode: Mobility mode, or None (unknown: limb saturation is then always checked).
        contact_z: (4,) wheel-contact heights in R from the limb encoders (m).
        mapped_contact_z: (4,) the map's contact heights in G where the rover is, or None.
        stall: The drive history's stats, this frame included.
    """

    frame: SensorFrame
    pose: Pose
    roll: float
    pitch: float
    yaw: float
    commanded_vx_mps: float
    commanded_wz_rad_s: float
    mode: Mode | str | None
    contact_z: np.ndarray
    mapped_contact_z: np.ndarray | None
    stall: StallStats

    @property
    def t_s(self) -> float:
        return self.frame.t_s


class Detector(ABC):
    """One failure check; ``check`` is called once per frame, in the monitor's order.

    ``found`` holds what the detectors before this one found at this frame (a no-progress
    stall is not reported beside a snag). State lives in the detector; the monitor builds
    fresh ones to reset.
    """

    kinds: tuple[FailureKind, ...] = ()

    def __init__(self, spec: RoverSpec, config: MonitorConfig) -> None:
        self.spec, self.config = spec, config

    @abstractmethod
    def check(self, obs: Observation, found: Mapping[FailureKind, Finding]) -> Finding | None:
        """The finding at this frame, or None."""


class StuckDetector(Detector):
    """Hub snag or stuck on a face / overhang: high drive current and no progress.

    Needs no command (a rover pushing into a face while told to stand still is stuck too).
    A large steering torque (the snag acts on the hub, beside the steering axis) makes it a
    hub snag, blamed on the limb with the largest torque; without it the wheel with the
    highest current is stuck on a vertical face or under an overhang.
    """

    kinds = (FailureKind.HUB_SNAG, FailureKind.OVERHANG_STUCK)

    def __init__(self, spec: RoverSpec, config: MonitorConfig) -> None:
        super().__init__(spec, config)
        m = spec.drive_motor
        self.drive_current_limit_a = spec.wheel_torque_limit_nm / (m.k_emf_vs_per_rad * m.gear_ratio)

    def check(self, obs: Observation, found: Mapping[FailureKind, Finding]) -> Finding | None:
        s, cfg = obs.stall, self.config
        if not (s.full and s.moved_m < cfg.stuck_progress_m and
                s.mean_drive_a >= cfg.drive_current_fraction * self.drive_current_limit_a):
            return None
        if s.mean_steer_nm >= cfg.snag_steer_torque_nm:
            return Finding(FailureKind.HUB_SNAG,
                           f"drive current {s.mean_drive_a:.1f} A, steering torque "
                           f"{s.mean_steer_nm:.1f} N m, moved {s.moved_m:.2f} m in {s.span_s:.1f} s",
                           int(np.argmax(s.wheel_steer_nm)))
        return Finding(FailureKind.OVERHANG_STUCK,
                       f"drive current {s.mean_drive_a:.1f} A, moved {s.moved_m:.2f} m in "
                       f"{s.span_s:.1f} s", int(np.argmax(s.wheel_drive_a)))


class NoProgressDetector(Detector):
    """Commanded to move, moving under ``progress_fraction`` of it for ``no_progress_s``.

    Not reported at a frame where the rover is found stuck (StuckDetector runs first).
    """

    kinds = (FailureKind.NO_PROGRESS,)

    def __init__(self, spec: RoverSpec, config: MonitorConfig) -> None:
        super().__init__(spec, config)
        self.stall_since_s: float | None = None

    def check(self, obs: Observation, found: Mapping[FailureKind, Finding]) -> Finding | None:
        s, cfg, t = obs.stall, self.config, obs.t_s
        expected = abs(obs.commanded_vx_mps) * s.span_s + abs(obs.commanded_wz_rad_s) * s.span_s * 0.7
        if not (s.full and expected > 0.05 and s.moved_m < cfg.progress_fraction * expected):
            self.stall_since_s = None
            return None
        self.stall_since_s = t if self.stall_since_s is None else self.stall_since_s
        if t - self.stall_since_s < cfg.no_progress_s or FailureKind.HUB_SNAG in found or \
                FailureKind.OVERHANG_STUCK in found:
            return None
        return Finding(FailureKind.NO_PROGRESS,
                       f"moved {s.moved_m:.2f} m of {expected:.2f} m commanded",
                       int(np.argmax(s.wheel_drive_a)))


@dataclass(frozen=True)
class LoadSample:
    """One frame of wheel loads (4,) (N, z in R) and levelled wheel heights (4,) (m)."""

    t_s: float
    load_n: np.ndarray
    heights_m: np.ndarray


@dataclass
class LoadDrop:
    """A wheel that lost its load fast: a collapse if its corner sinks soon after."""

    t_s: float
    heights_before_m: np.ndarray  # (4,) levelled wheel heights before the drop
    load_before_n: float
    load_after_n: float
    peak_rate_rad_s: float = 0.0


class CollapseDetector(Detector):
    """The crust gives way (paper Fig. 6b).

    While driving, one wheel's load collapses within ``collapse_window_s`` (a candidate
    ``LoadDrop``); within ``collapse_confirm_s`` the body rotates fast and that wheel's
    corner sinks relative to the other three (levelled by the gyro-integrated tilt). With
    the map's contact heights given, the wheel must also lie below the map. A wheel that
    merely lifts off (a locked stance rocking onto its other diagonal) rises: not a collapse.
    """

    kinds = (FailureKind.COLLAPSE,)

    def __init__(self, spec: RoverSpec, config: MonitorConfig) -> None:
        super().__init__(spec, config)
        self.tilt = np.zeros(2)  # gyro-integrated roll, pitch (rad), relative
        self.drops: dict[int, LoadDrop] = {}  # wheel -> its pending collapse candidate
        self._loads: deque[LoadSample] = deque()
        self._rates: deque[tuple[float, float]] = deque()  # (t_s, max |roll, pitch rate|)
        self._last_t: float | None = None
        self._last_motion_t = -math.inf

    def check(self, obs: Observation, found: Mapping[FailureKind, Finding]) -> Finding | None:
        cfg, spec, t, frame = self.config, self.spec, obs.t_s, obs.frame
        load = np.asarray(frame.wheel_wrenches_rover[:, 2], dtype=float)
        gyro = np.asarray(frame.gyro_rad_s, dtype=float)
        if self._last_t is not None:
            self.tilt = self.tilt + gyro[:2] * max(t - self._last_t, 0.0)
        self._last_t = t
        heights = self.wheel_heights(obs.contact_z)
        self._loads.append(LoadSample(t, load, heights))
        if abs(obs.commanded_vx_mps) > 1e-6 or abs(obs.commanded_wz_rad_s) > 1e-6:
            self._last_motion_t = t
        self._rates.append((t, float(np.max(np.abs(frame.gyro_rad_s[:2])))))
        while self._loads and self._loads[0].t_s < t - 3.0 * cfg.collapse_window_s:
            self._loads.popleft()
        while self._rates and self._rates[0][0] < t - cfg.collapse_window_s:
            self._rates.popleft()
        before = [s for s in self._loads if s.t_s <= t - cfg.collapse_window_s]
        rate = max(r for _, r in self._rates)
        if before:
            ref = np.mean([s.load_n for s in before], axis=0)
            share = (spec.total_mass_kg - 4 * spec.mass_below_force_sensor_kg) * 9.81 / 4.0
            dropped = (ref > 0.5 * share) & (load < cfg.collapse_drop_fraction * ref)
            h_ref = np.mean([s.heights_m for s in before], axis=0)
            # Only under a rolling or turning rover: standing still (planning, and the stance
            # settling at the start) loads no crust anew and gave false collapses.
            driven = t - self._last_motion_t <= cfg.collapse_confirm_s
            for w in (np.flatnonzero(dropped).tolist() if driven else []):
                # A candidate: the wheel lost its load; the corner's sink may come later
                # (a locked stance first balances on its other diagonal, then tips).
                self.drops.setdefault(w, LoadDrop(t, h_ref, float(ref[w]), float(load[w])))
        below = self.below_map_m(obs) if self.drops else None
        for i, cand in list(self.drops.items()):
            if t - cand.t_s > cfg.collapse_confirm_s:
                del self.drops[i]
                continue
            cand.peak_rate_rad_s = max(cand.peak_rate_rad_s, rate)
            sink = heights - cand.heights_before_m
            sink -= sink.mean()
            if sink[i] <= -cfg.collapse_sink_m and cand.peak_rate_rad_s >= cfg.collapse_rate_rad_s and \
                    (below is None or below[i] >= cfg.collapse_below_map_m):
                del self.drops[i]
                return Finding(FailureKind.COLLAPSE,
                               f"limb {i + 1} load {cand.load_before_n:.0f} -> "
                               f"{cand.load_after_n:.0f} N in {cfg.collapse_window_s} s, then sank "
                               f"{-sink[i]:.3f} m in {t - cand.t_s:.1f} s, body rate "
                               f"{cand.peak_rate_rad_s:.2f} rad/s", i)
        return None

    def below_map_m(self, obs: Observation) -> np.ndarray | None:
        """(4,) how far each wheel contact (odometry + encoder heights in R) lies below the map (m)."""
        if obs.mapped_contact_z is None:
            return None
        contacts_r = np.column_stack([self.spec.footprint_array, obs.contact_z])
        z_world = (obs.pose.matrix()[:3, :3] @ contacts_r.T)[2] + obs.pose.z
        return np.asarray(obs.mapped_contact_z, dtype=float) - z_world

    def wheel_heights(self, contact_z: np.ndarray) -> np.ndarray:
        """(4,) wheel contact heights (m) in a frame levelled by the gyro-integrated tilt.

        Small-angle: a contact at (x, y, z) in R moves by roll * y - pitch * x; z comes from
        the limb encoders (``contact_z``). Only changes over the collapse window are used.
        """
        fp = self.spec.footprint_array
        roll, pitch = float(self.tilt[0]), float(self.tilt[1])
        return np.asarray(contact_z + roll * fp[:, 1] - pitch * fp[:, 0], dtype=float)


class OverheatingDetector(Detector):
    """A winding temperature past the rover's thermal limit."""

    kinds = (FailureKind.OVERHEATING,)

    def check(self, obs: Observation, found: Mapping[FailureKind, Finding]) -> Finding | None:
        temps = obs.frame.winding_temps_c
        hot = np.unravel_index(int(np.argmax(temps)), temps.shape)
        temp, limit = float(temps[hot]), self.spec.thermal.limit_c
        if not temp > limit:
            return None
        return Finding(FailureKind.OVERHEATING, f"limb {hot[0] + 1} {JOINT_NAMES[hot[1]]} winding "
                                                f"{temp:.0f} C > {limit:.0f} C")


class TipOverDetector(Detector):
    """Roll or pitch past the rover's tip-over limit."""

    kinds = (FailureKind.TIP_OVER,)

    def check(self, obs: Observation, found: Mapping[FailureKind, Finding]) -> Finding | None:
        if not max(abs(obs.roll), abs(obs.pitch)) > self.spec.tip_over_limit_rad:
            return None
        return Finding(FailureKind.TIP_OVER, f"roll {math.degrees(obs.roll):.0f} deg, "
                                             f"pitch {math.degrees(obs.pitch):.0f} deg")


class LimbSaturationDetector(Detector):
    """A limb held within ``saturation_margin_m`` of its stroke for ``saturation_s``.

    Checked in ACTIVE mode only (or when the mode is unknown): a passive, locked stance
    sits wherever the terrain puts it.
    """

    kinds = (FailureKind.LIMB_SATURATION,)

    def __init__(self, spec: RoverSpec, config: MonitorConfig) -> None:
        super().__init__(spec, config)
        self.saturated_since_s: float | None = None

    def check(self, obs: Observation, found: Mapping[FailureKind, Finding]) -> Finding | None:
        if obs.mode is not None and Mode(obs.mode) is not Mode.ACTIVE:
            return None
        z, m, spec = obs.contact_z, self.config.saturation_margin_m, self.spec
        sat = (z > spec.contact_z_min_retraction_m - m) | (z < spec.contact_z_max_extension_m + m)
        if not sat.any():
            self.saturated_since_s = None
            return None
        t = obs.t_s
        self.saturated_since_s = t if self.saturated_since_s is None else self.saturated_since_s
        if t - self.saturated_since_s < self.config.saturation_s:
            return None
        i = int(np.argmax(sat))
        return Finding(FailureKind.LIMB_SATURATION, f"limb {i + 1} contact z {z[i]:.3f} m at its "
                                                    "stroke limit", i)


DETECTORS: tuple[type[Detector], ...] = (StuckDetector, NoProgressDetector, CollapseDetector,
                                         OverheatingDetector, TipOverDetector,
                                         LimbSaturationDetector)
"""The monitor's checks, in the order it runs them (NoProgress after Stuck)."""
