"""Detects the traverse-ending failures of paper V from proprioception and odometry.

Kinds (``FailureKind``) and how each is recognised from a SensorFrame plus the odometry
pose (world_from_rover in G) and the commanded twist; each is one detector class in
``failure_detectors``:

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

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.failure_detectors import (
    DETECTORS,
    Detector,
    DriveHistory,
    Finding,
    Observation,
    StuckDetector,
)
from server.autonomy.failure_types import PAPER_CLASS, FailureEvent, FailureKind, MonitorConfig
from server.autonomy.limb_kinematics import contact_heights_m
from server.autonomy.path import Mode
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose

__all__ = ["PAPER_CLASS", "FailureEvent", "FailureKind", "FailureMonitor", "MonitorConfig"]


class FailureMonitor:
    """Watches sensor frames and odometry for failures.

    Args:
        spec: Rover limits (drive torque, thermal limit, tip-over, stroke).
        config: Thresholds.
    """

    def __init__(self, spec: RoverSpec, config: MonitorConfig | None = None) -> None:
        self.spec = spec
        self.config = config or MonitorConfig()
        self.drive_current_limit_a = StuckDetector(spec, self.config).drive_current_limit_a
        self.events: list[FailureEvent] = []
        self._clear_state()

    def _clear_state(self) -> None:
        self.history = DriveHistory(self.config.stall_window_s)
        self.detectors: tuple[Detector, ...] = tuple(d(self.spec, self.config) for d in DETECTORS)
        self._active: dict[FailureKind, bool] = {}
        self._clear_since: dict[FailureKind, float] = {}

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
        roll, pitch, yaw = odom_pose.rpy()
        if commanded_vx_mps is None:
            commanded_vx_mps = float(np.mean(frame.joint_velocities_rad_s[:, 4])) * \
                self.spec.wheel_radius_m
        obs = Observation(
            frame=frame, pose=odom_pose, roll=roll, pitch=pitch, yaw=yaw,
            commanded_vx_mps=commanded_vx_mps, commanded_wz_rad_s=commanded_wz_rad_s, mode=mode,
            contact_z=contact_heights_m(self.spec, frame.joint_positions_rad[:, :3]),
            mapped_contact_z=mapped_contact_z,
            stall=self.history.add(frame, odom_pose.x, odom_pose.y, yaw))
        found: dict[FailureKind, Finding] = {}
        for detector in self.detectors:
            finding = detector.check(obs, found)
            if finding is not None:
                found[finding.kind] = finding
        return self._latch(found, t, odom_pose.x, odom_pose.y)

    def _latch(self, found: dict[FailureKind, Finding], t: float, x: float,
               y: float) -> list[FailureEvent]:
        """Report each kind found that is armed; re-arm kinds clear for ``rearm_s``."""
        new: list[FailureEvent] = []
        for kind in FailureKind:
            finding = found.get(kind)
            if finding is not None:
                self._clear_since.pop(kind, None)
                if not self._active.get(kind, False):
                    self._active[kind] = True
                    ev = FailureEvent(kind=kind, t_s=t, x=x, y=y, detail=finding.detail,
                                      wheel=finding.wheel)
                    new.append(ev)
                    self.events.append(ev)
            elif self._active.get(kind, False):
                since = self._clear_since.setdefault(kind, t)
                if t - since >= self.config.rearm_s:
                    self._active[kind] = False
                    self._clear_since.pop(kind, None)
        return new
