"""What a mission reports: live telemetry and the final result.

Frames: poses are R in the world frame G (z up); units SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from server.autonomy.path import PlannedPath
from server.autonomy.transforms import Pose
from server.mission.config import MissionConfig

MissionStatus = Literal["completed", "failed", "cancelled", "error"]


@dataclass
class Telemetry:
    """A snapshot of a running mission (sent ~2 Hz sim time to the console and API).

    Attributes:
        t_s: Sim time (s).
        world_from_rover: Truth pose of R in G.
        estimate: Localizer's pose of R in G.
        tracker_state: What the navigator is doing, one of ``navigator.TICK_STATES``: the
            tracker's "steer" | "drive" | "reached" while tracking, else "wait_map" |
            "plan" | "stop" | "backing" (recovery) | "cool" (thermal hold) | "localizing"
            | "done". (A paused mission sends no telemetry.)
        waypoint_index: Index of the waypoint being tracked in the current plan.
        goal_index: Index of the goal being driven to.
        mode: Mobility mode in use ("passive" | "active").
        speed_mps: Forward speed of R (truth, m/s).
        distance_m: Translational distance so far (m).
        energy_kj_per_m: Eq. (2) energy per metre so far (kJ/m).
        failures: Disengagements so far.
        recoveries: Successful recoveries so far.
        localization_health: "ok" | "degraded" | "lost".
        wheel4_contact_z_m: Executed wheel-4 contact height (truth, m).
        wheel4_planned_z_m: Planned wheel-4 contact height at the nearest path pose (m).
        motor_current_max_a: Largest |motor current| over all joints (A).
        motor_current_mean_a: Mean |motor current| over all joints (A).
        new_plan: The PlannedPath produced since the previous telemetry, else None.
        keep_outs: The navigator's keep-out discs so far (``KeepOut.to_dict()`` each: x, y,
            radius_m, z_top_m in G, kind).
        plan_reason: Why new_plan was made (a ``PlanReason`` value: "approved", "start",
            "next_goal", "off_path", "local_map", "recovery", "thermal_hold"), else None.
    """

    t_s: float
    world_from_rover: Pose
    estimate: Pose
    tracker_state: str
    waypoint_index: int
    goal_index: int
    mode: str
    speed_mps: float
    distance_m: float
    energy_kj_per_m: float
    failures: int
    recoveries: int
    localization_health: str
    wheel4_contact_z_m: float
    wheel4_planned_z_m: float | None
    motor_current_max_a: float
    motor_current_mean_a: float
    new_plan: PlannedPath | None = None
    keep_outs: list[dict[str, Any]] = field(default_factory=list)
    plan_reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "t_s": self.t_s, "world_from_rover": self.world_from_rover.to_dict(),
            "estimate": self.estimate.to_dict(), "tracker_state": self.tracker_state,
            "waypoint_index": self.waypoint_index, "goal_index": self.goal_index,
            "mode": self.mode, "speed_mps": self.speed_mps, "distance_m": self.distance_m,
            "energy_kj_per_m": self.energy_kj_per_m, "failures": self.failures,
            "recoveries": self.recoveries, "localization_health": self.localization_health,
            "wheel4_contact_z_m": self.wheel4_contact_z_m,
            "wheel4_planned_z_m": self.wheel4_planned_z_m,
            "motor_current_max_a": self.motor_current_max_a,
            "motor_current_mean_a": self.motor_current_mean_a,
            "new_plan": None if self.new_plan is None else self.new_plan.to_dict(),
            "keep_outs": [dict(k) for k in self.keep_outs],
            "plan_reason": self.plan_reason,
        }


METRIC_KEYS = (
    "distance_m", "rot_distance_m", "rmse_wheel_contact_m", "failures", "recoveries",
    "energy_kj_per_m", "hotel_kj", "plan_time_s", "time_to_goal_s", "wall_s", "sim_s",
)


@dataclass
class MissionResult:
    """The outcome of one mission.

    Attributes:
        status: "completed" | "failed" | "cancelled" | "error".
        metrics: Keys METRIC_KEYS (plus extras such as disengagement_rate_per_10m,
            raw_events, goals_reached); see server/autonomy/metrics.py for definitions.
        events: Raw failure events (kind, t_s, x, y, detail), recovered or not.
        failure_class: Kind of the event that ended a failed mission, else None.
        plans: Every PlannedPath made, in order (an approved plan first).
        plan_events: One per plan, in order: kind "plan", t_s, reason (a ``PlanReason``
            value), goal_index, x, y (the estimate where it was made, G, m); the reasons
            "off_path", "local_map", "recovery" and "thermal_hold" are re-plans.
        track: Executed truth poses of R in G, downsampled (one per control step).
        config: The config that was run.
        message: Human-readable reason for failed / error status ("" when completed).
        log_path: The MCAP run log, when out_dir was given.
        trace: Per-tick arrays for figures (truth_xyz, estimate_xyz, contacts,
            planned_wheel4_z, ...); not part of to_dict().
    """

    status: str
    metrics: dict[str, Any]
    events: list[dict[str, Any]] = field(default_factory=list)
    failure_class: str | None = None
    plans: list[PlannedPath] = field(default_factory=list)
    plan_events: list[dict[str, Any]] = field(default_factory=list)
    track: list[Pose] = field(default_factory=list)
    config: MissionConfig | None = None
    message: str = ""
    log_path: Path | None = None
    trace: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``rover mission run --json`` (metrics flattened to the top level)."""
        out: dict[str, Any] = {"status": self.status}
        out.update(self.metrics)
        out["events"] = list(self.events)
        out["failure_class"] = self.failure_class
        out["message"] = self.message
        out["n_plans"] = len(self.plans)
        out["plan_events"] = list(self.plan_events)
        out["config"] = None if self.config is None else self.config.to_dict()
        out["log_path"] = None if self.log_path is None else str(self.log_path)
        return out
