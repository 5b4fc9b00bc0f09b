"""The failure monitor's vocabulary: the kinds, the event it reports and its thresholds.

Shared by ``failure_detectors`` (one small class per check) and ``failure_monitor`` (which
runs them and latches what they find); both re-export what they use from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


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
