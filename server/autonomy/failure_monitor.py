"""Detects the traverse-ending failures of paper V from proprioception and odometry.

Kinds (``FailureKind``) and how each is recognised from a SensorFrame plus the odometry
pose (world_from_rover in G) and the commanded twist:

- hub_snag: drive currents high and little progress, while a steering joint carries a
  large yaw torque (the snag acts on the hub, beside the steering axis).
- overhang_stuck: drive currents high and little progress with no such steering torque
  (a wheel pushed back by a vertical face or held under an overhang).
- collapse: while driving, one wheel's load collapses within a fraction of a second while the body
  rotates fast and that wheel sinks relative to the other three (the crust gave way,
  paper Fig. 6b). A wheel that merely lifts off (a locked-limb stance rocking onto its
  other diagonal) also loses its load fast, but its corner rises: not a collapse.
- overheating: a winding temperature past the thermal limit.
- tip_over: roll or pitch past the rover's tip-over limit.
- limb_saturation: a limb held at its stroke limit (active suspension).
- no_progress: commanded to drive but not moving, without high currents.

``PAPER_CLASS`` maps kinds to the paper's failure classes. Each kind is reported once,
then re-armed after its condition has been clear for ``rearm_s``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.limb_kinematics import contact_heights_m
from server.autonomy.path import Mode
from server.autonomy.rover_io import JOINT_NAMES, SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose


class FailureKind(str, Enum):  # noqa: UP042 (string values are the contract)
    HUB_SNAG = "hub_snag"
    OVERHANG_STUCK = "overhang_stuck"
    COLLAPSE = "collapse"
    OVERHEATING = "overheating"
    TIP_OVER = "tip_over"
    LIMB_SATURATION = "limb_saturation"
    NO_PROGRESS = "no_progress"


PAPER_CLASS: dict[FailureKind, str] = {
    FailureKind.HUB_SNAG: "hub snag",
    FailureKind.OVERHANG_STUCK: "overhang/vertical",
    FailureKind.COLLAPSE: "collapse",
    FailureKind.OVERHEATING: "overheating",
    FailureKind.TIP_OVER: "other",
    FailureKind.LIMB_SATURATION: "other",
    FailureKind.NO_PROGRESS: "other",
}


@dataclass(frozen=True)
class FailureEvent:
    """One detected failure: what, when (sim s) and where (odometry x, y in G, m).

    ``wheel`` is the offending limb (0-3, limbs 1-4): for a hub snag the one whose steering
    joint carries the largest yaw torque, for a stuck wheel or no progress the one with the
    highest drive current, for a collapse the sunk wheel, for saturation the saturated
    limb; -1 when no single wheel stands out (tip-over, overheating).
    """

    kind: FailureKind
    t_s: float
    x: float
    y: float
    detail: str
    wheel: int = -1

    def to_dict(self) -> dict[str, object]:
        return {"kind": self.kind.value, "t_s": self.t_s, "x": self.x, "y": self.y,
                "detail": self.detail, "paper_class": PAPER_CLASS[self.kind],
                "wheel": self.wheel}


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds of the failure monitor.

    Attributes:
        stall_window_s: Window over which progress is judged (s).
        stuck_progress_m: Moved less than this over the window with high drive currents ->
            stuck (hub snag or overhang/vertical face) (m).
        progress_fraction: Not progressing when the displacement over the window is below
            this fraction of the commanded one.
        drive_current_fraction: "High" drive current, as a fraction of the current at the
            drive torque limit.
        snag_steer_torque_nm: Steering-joint torque that marks a hub snag (N m).
        no_progress_s: Stalled this long without high currents -> no_progress (s).
        collapse_drop_fraction: A wheel load falling below this fraction of its recent level...
        collapse_window_s: ...within this time...
        collapse_rate_rad_s: ...while |roll or pitch rate| exceeds this...
        collapse_sink_m: ...and, within collapse_confirm_s of the drop, the unloaded wheel
            sank at least this much relative to the mean of the four (levelled:
            gyro-integrated tilt plus limb encoders) -> collapse.
        collapse_confirm_s: How long after a load drop the sink may come (s).
        collapse_below_map_m: With the map's contact heights given, the sunk wheel must lie
            this far below them (m); the site's fragile patches hide 8-20 cm pits.
        saturation_margin_m: A contact this close to a stroke limit is saturated (m).
        saturation_s: Saturated this long -> limb_saturation (s).
        rearm_s: A kind is reported again only after its condition was clear this long (s).
    """

    stall_window_s: float = 3.0
    stuck_progress_m: float = 0.05
    progress_fraction: float = 0.25
    drive_current_fraction: float = 0.6
    snag_steer_torque_nm: float = 6.0
    no_progress_s: float = 8.0
    collapse_drop_fraction: float = 0.35
    collapse_window_s: float = 0.5
    collapse_rate_rad_s: float = 0.15
    collapse_sink_m: float = 0.05
    collapse_confirm_s: float = 2.5
    collapse_below_map_m: float = 0.06
    saturation_margin_m: float = 0.01
    saturation_s: float = 1.0
    rearm_s: float = 5.0


@dataclass
class _LoadDrop:
    """A wheel that lost its load fast: a collapse if its corner sinks soon after."""

    t_s: float
    heights_before_m: np.ndarray  # (4,) levelled wheel heights before the drop
    load_before_n: float
    load_after_n: float
    peak_rate_rad_s: float = 0.0


class FailureMonitor:
    """Watches sensor frames and odometry for failures.

    Args:
        spec: Rover limits (drive torque, thermal limit, tip-over, stroke).
        config: Thresholds.
    """

    def __init__(self, spec: RoverSpec, config: MonitorConfig | None = None) -> None:
        self.spec = spec
        self.config = config or MonitorConfig()
        m = spec.drive_motor
        self.drive_current_limit_a = spec.wheel_torque_limit_nm / (m.k_emf_vs_per_rad * m.gear_ratio)
        self.events: list[FailureEvent] = []
        self._clear_state()

    def _clear_state(self) -> None:
        self._hist: deque[tuple[float, float, float, float, float, float]] = deque()
        self._loads: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self._tilt = np.zeros(2)  # gyro-integrated roll, pitch (rad), relative
        self._last_t: float | None = None
        self._drops: dict[int, _LoadDrop] = {}  # wheel -> its pending collapse candidate
        self._last_motion_t = -math.inf
        self._rates: deque[tuple[float, float]] = deque()
        self._active: dict[FailureKind, bool] = {}
        self._clear_since: dict[FailureKind, float] = {}
        self._stall_since: float | None = None
        self._sat_since: float | None = None
        # Per-wheel |drive current| (A) and |steering torque| (N m), smoothed over ~1 s:
        # which wheel is the offending one when a stall is reported.
        self._wheel_i = np.zeros(4)
        self._wheel_tau = np.zeros(4)
        self._wheel_t: float | None = None

    def reset(self) -> None:
        """Forget history and re-arm every kind (after a recovery); ``events`` is kept."""
        self._clear_state()

    def update(self, frame: SensorFrame, odom_pose: Pose, commanded_vx_mps: float | None = None,
               commanded_wz_rad_s: float = 0.0, mode: Mode | str | None = None,
               mapped_contact_z: np.ndarray | None = None) -> list[FailureEvent]:
        """Fold in one frame; returns the failures newly detected at it.

        Args:
            frame: Sensor frame.
            odom_pose: Estimated world_from_rover (G).
            commanded_vx_mps: Commanded forward speed (m/s); None infers it from the wheel rates.
            commanded_wz_rad_s: Commanded yaw rate (rad/s).
            mode: Mobility mode; limb saturation is only checked in ACTIVE (None: always).
            mapped_contact_z: (4,) the map's wheel-contact heights in G where the rover is
                (e.g. the planned contacts at the nearest path pose), or None. Given, a
                collapse also needs the sunk wheel to lie ``collapse_below_map_m`` below
                it: a crest or hollow the map holds is terrain, a hole it lacks is not.
        """
        t = frame.t_s
        if not math.isfinite(t):
            raise InvalidInput(f"frame time must be finite, got {t}")
        cfg, spec = self.config, self.spec
        x, y = odom_pose.x, odom_pose.y
        roll, pitch, yaw = odom_pose.rpy()
        if commanded_vx_mps is None:
            commanded_vx_mps = float(np.mean(frame.joint_velocities_rad_s[:, 4])) * spec.wheel_radius_m
        drive_i = float(np.max(np.abs(frame.motor_currents_a[:, 4])))
        steer_tau = float(np.max(np.abs(frame.joint_torques_nm[:, 3])))
        self._hist.append((t, x, y, yaw, drive_i, steer_tau))
        while self._hist and self._hist[0][0] < t - cfg.stall_window_s:
            self._hist.popleft()
        found: dict[FailureKind, str | None] = {k: None for k in FailureKind}
        a = 1.0 if self._wheel_t is None else min(max(t - self._wheel_t, 0.0) / 1.0, 1.0)
        self._wheel_t = t
        self._wheel_i += a * (np.abs(frame.motor_currents_a[:, 4]) - self._wheel_i)
        self._wheel_tau += a * (np.abs(frame.joint_torques_nm[:, 3]) - self._wheel_tau)
        wheel: dict[FailureKind, int] = {
            FailureKind.HUB_SNAG: int(np.argmax(self._wheel_tau)),
            FailureKind.OVERHANG_STUCK: int(np.argmax(self._wheel_i)),
            FailureKind.NO_PROGRESS: int(np.argmax(self._wheel_i))}

        # Stalls: hub snag / stuck on a face or overhang (high drive current, not moving,
        # needs no command) and no progress (commanded to move, not moving).
        t0, x0, y0, yaw0 = self._hist[0][:4]
        span = t - t0
        full = span >= 0.9 * cfg.stall_window_s
        moved = math.hypot(x - x0, y - y0) + 0.7 * abs(math.remainder(yaw - yaw0, 2 * math.pi))
        recent = [h for h in self._hist if h[0] >= t - 1.0]
        mean_i = float(np.mean([h[4] for h in recent]))
        mean_tau = float(np.mean([h[5] for h in recent]))
        if full and moved < cfg.stuck_progress_m and \
                mean_i >= cfg.drive_current_fraction * self.drive_current_limit_a:
            if mean_tau >= cfg.snag_steer_torque_nm:
                found[FailureKind.HUB_SNAG] = (f"drive current {mean_i:.1f} A, steering torque "
                                               f"{mean_tau:.1f} N m, moved {moved:.2f} m in {span:.1f} s")
            else:
                found[FailureKind.OVERHANG_STUCK] = (f"drive current {mean_i:.1f} A, moved "
                                                     f"{moved:.2f} m in {span:.1f} s")
        expected = abs(commanded_vx_mps) * span + abs(commanded_wz_rad_s) * span * 0.7
        if full and expected > 0.05 and moved < cfg.progress_fraction * expected:
            self._stall_since = t if self._stall_since is None else self._stall_since
            if t - self._stall_since >= cfg.no_progress_s and found[FailureKind.HUB_SNAG] is None \
                    and found[FailureKind.OVERHANG_STUCK] is None:
                found[FailureKind.NO_PROGRESS] = f"moved {moved:.2f} m of {expected:.2f} m commanded"
        else:
            self._stall_since = None

        # Collapse: a wheel's load falls away fast while the body rotates fast and that
        # wheel sinks relative to the others.
        load = np.asarray(frame.wheel_wrenches_rover[:, 2], dtype=float)
        gyro = np.asarray(frame.gyro_rad_s, dtype=float)
        if self._last_t is not None:
            self._tilt = self._tilt + gyro[:2] * max(t - self._last_t, 0.0)
        self._last_t = t
        contact_z = contact_heights_m(spec, frame.joint_positions_rad[:, :3])  # (4,) in R
        heights = self._wheel_heights(contact_z)
        self._loads.append((t, load, heights))
        if abs(commanded_vx_mps) > 1e-6 or abs(commanded_wz_rad_s) > 1e-6:
            self._last_motion_t = t
        self._rates.append((t, float(np.max(np.abs(frame.gyro_rad_s[:2])))))
        while self._loads and self._loads[0][0] < t - 3.0 * cfg.collapse_window_s:
            self._loads.popleft()
        while self._rates and self._rates[0][0] < t - cfg.collapse_window_s:
            self._rates.popleft()
        before = [(ld, h) for (tt, ld, h) in self._loads if tt <= t - cfg.collapse_window_s]
        rate = max(r for _, r in self._rates)
        if before:
            ref = np.mean([b[0] for b in before], axis=0)
            share = (spec.total_mass_kg - 4 * spec.mass_below_force_sensor_kg) * 9.81 / 4.0
            dropped = (ref > 0.5 * share) & (load < cfg.collapse_drop_fraction * ref)
            h_ref = np.mean([b[1] for b in before], axis=0)
            # Only under a rolling or turning rover: standing still (planning, and the stance
            # settling at the start) loads no crust anew and gave false collapses.
            driven = t - self._last_motion_t <= cfg.collapse_confirm_s
            for w in (np.flatnonzero(dropped).tolist() if driven else []):
                # A candidate: the wheel lost its load; the corner's sink may come later
                # (a locked stance first balances on its other diagonal, then tips).
                self._drops.setdefault(w, _LoadDrop(t, h_ref, float(ref[w]), float(load[w])))
        below = self._below_map_m(odom_pose, contact_z, mapped_contact_z) if self._drops else None
        for i, cand in list(self._drops.items()):
            if t - cand.t_s > cfg.collapse_confirm_s:
                del self._drops[i]
                continue
            cand.peak_rate_rad_s = max(cand.peak_rate_rad_s, rate)
            sink = heights - cand.heights_before_m
            sink -= sink.mean()
            if sink[i] <= -cfg.collapse_sink_m and cand.peak_rate_rad_s >= cfg.collapse_rate_rad_s and \
                    (below is None or below[i] >= cfg.collapse_below_map_m):
                found[FailureKind.COLLAPSE] = (
                    f"limb {i + 1} load {cand.load_before_n:.0f} -> {cand.load_after_n:.0f} N in "
                    f"{cfg.collapse_window_s} s, then sank {-sink[i]:.3f} m in {t - cand.t_s:.1f} s, "
                    f"body rate {cand.peak_rate_rad_s:.2f} rad/s")
                wheel[FailureKind.COLLAPSE] = i
                del self._drops[i]
                break

        # Overheating, tip-over, limb saturation.
        hot = np.unravel_index(int(np.argmax(frame.winding_temps_c)), frame.winding_temps_c.shape)
        temp = float(frame.winding_temps_c[hot])
        if temp > spec.thermal.limit_c:
            found[FailureKind.OVERHEATING] = (f"limb {hot[0] + 1} {JOINT_NAMES[hot[1]]} winding "
                                              f"{temp:.0f} C > {spec.thermal.limit_c:.0f} C")
        tilt = max(abs(roll), abs(pitch))
        if tilt > spec.tip_over_limit_rad:
            found[FailureKind.TIP_OVER] = f"roll {math.degrees(roll):.0f} deg, pitch {math.degrees(pitch):.0f} deg"
        if mode is None or Mode(mode) is Mode.ACTIVE:
            z = contact_heights_m(spec, frame.joint_positions_rad[:, :3])
            m = cfg.saturation_margin_m
            sat = (z > spec.contact_z_min_retraction_m - m) | (z < spec.contact_z_max_extension_m + m)
            if sat.any():
                self._sat_since = t if self._sat_since is None else self._sat_since
                if t - self._sat_since >= cfg.saturation_s:
                    i = int(np.argmax(sat))
                    wheel[FailureKind.LIMB_SATURATION] = i
                    found[FailureKind.LIMB_SATURATION] = f"limb {i + 1} contact z {z[i]:.3f} m at its stroke limit"
            else:
                self._sat_since = None
        return self._latch(found, t, x, y, wheel)

    def _below_map_m(self, odom_pose: Pose, contact_z: np.ndarray,
                     mapped_contact_z: np.ndarray | None) -> np.ndarray | None:
        """(4,) how far each wheel contact (odometry + encoder heights in R) lies below the map (m)."""
        if mapped_contact_z is None:
            return None
        contacts_r = np.column_stack([self.spec.footprint_array, contact_z])
        z_world = (odom_pose.matrix()[:3, :3] @ contacts_r.T)[2] + odom_pose.z
        return np.asarray(mapped_contact_z, dtype=float) - z_world

    def _wheel_heights(self, contact_z: np.ndarray) -> np.ndarray:
        """(4,) wheel contact heights (m) in a frame levelled by the gyro-integrated tilt.

        Small-angle: a contact at (x, y, z) in R moves by roll * y - pitch * x; z comes from
        the limb encoders (``contact_z``). Only changes over the collapse window are used.
        """
        fp = self.spec.footprint_array
        roll, pitch = float(self._tilt[0]), float(self._tilt[1])
        return np.asarray(contact_z + roll * fp[:, 1] - pitch * fp[:, 0], dtype=float)

    def _latch(self, found: dict[FailureKind, str | None], t: float, x: float, y: float,
               wheel: dict[FailureKind, int]) -> list[FailureEvent]:
        new: list[FailureEvent] = []
        for kind, detail in found.items():
            if detail is not None:
                self._clear_since.pop(kind, None)
                if not self._active.get(kind, False):
                    self._active[kind] = True
                    ev = FailureEvent(kind=kind, t_s=t, x=x, y=y, detail=detail,
                                      wheel=wheel.get(kind, -1))
                    new.append(ev)
                    self.events.append(ev)
            elif self._active.get(kind, False):
                since = self._clear_since.setdefault(kind, t)
                if t - since >= self.config.rearm_s:
                    self._active[kind] = False
                    self._clear_since.pop(kind, None)
        return new
