"""What a mission reports: live telemetry, each new plan, its failure events and the result.

Each message is a dataclass on ``wire.WireMessage`` and the one source of its wire form
(``to_dict`` / ``from_dict``); the API's pydantic models are checked against these
(tests/api/test_schema_messages.py). A live mission streams ``Telemetry`` and ``NewPlan``
(``encode_live`` / ``decode_live`` tag which). Frames: poses are R in the world frame G
(z up); units SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from server.autonomy.errors import InvalidInput
from server.autonomy.navigator_types import REPLAN_REASONS, PlanReason
from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut
from server.autonomy.transforms import Pose
from server.mission.config import MissionConfig
from server.mission.wire import WireMessage

MissionStatus = Literal["completed", "failed", "cancelled", "error"]


@dataclass
class Telemetry(WireMessage):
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
        keep_outs: The navigator's keep-out discs so far (x, y, radius_m, z_top_m in G, kind).

    A new plan is its own message (``NewPlan``, with its ``PlanEvent``), not part of
    the telemetry.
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
    keep_outs: list[KeepOut] = field(default_factory=list)


@dataclass
class PlanEvent(WireMessage):
    """The mission event of one plan: when, why and where it was made.

    Attributes:
        t_s: Sim time (s).
        reason: Why (``PlanReason``: approved, start, next_goal, or a re-plan).
        replan: Whether ``reason`` is a re-plan (``REPLAN_REASONS``: off_path, local_map,
            recovery, thermal_hold): the leg already had a path.
        goal_index: The goal it leads to.
        x, y: The estimate of R where it was made (G, m).
        kind: Always "plan" (the event's kind beside the failure events).
    """

    kind: Literal["plan"] = field(default="plan", kw_only=True)
    t_s: float
    reason: PlanReason
    replan: bool
    goal_index: int
    x: float
    y: float

    @staticmethod
    def of(t_s: float, reason: PlanReason | None, goal_index: int, x: float,
           y: float) -> PlanEvent:
        """The event of a plan made at ``t_s`` for ``reason`` (None: the first leg, START)."""
        reason = PlanReason.START if reason is None else PlanReason(reason)
        return PlanEvent(t_s=float(t_s), reason=reason, replan=reason in REPLAN_REASONS,
                         goal_index=int(goal_index), x=float(x), y=float(y))


@dataclass
class NewPlan(WireMessage):
    """A plan the mission made (or was given), streamed when it is made.

    Attributes:
        event: When, why and where (its mission event).
        path: The path.
    """

    event: PlanEvent
    path: PlannedPath


@dataclass
class FailureReport(WireMessage):
    """One failure event of a mission (the monitor's FailureEvent), recovered or not.

    Attributes:
        kind: A FailureKind value ("hub_snag", ...).
        t_s: Sim time (s).
        x, y: Odometry position of R (G, m).
        wheel: The offending limb 0-3, or -1.
        detail: What the monitor saw.
        kind_truth: What an observer would call it, when the world told
            (``server.mission.failure_truth``), else None.
    """

    kind: str
    t_s: float
    x: float
    y: float
    wheel: int = -1
    detail: str = ""
    kind_truth: str | None = None

    @staticmethod
    def of(event: Any, kind_truth: str | None = None) -> FailureReport:
        """From a FailureEvent (or any object with kind, t_s, x, y, wheel, detail)."""
        kind = getattr(event, "kind", "")
        return FailureReport(kind=str(getattr(kind, "value", kind)),
                             t_s=float(getattr(event, "t_s", 0.0)),
                             x=float(getattr(event, "x", math.nan)),
                             y=float(getattr(event, "y", math.nan)),
                             wheel=int(getattr(event, "wheel", -1)),
                             detail=str(getattr(event, "detail", "")), kind_truth=kind_truth)


@dataclass
class PlanProgress(WireMessage):
    """One improvement of a plan's best cost while it is being made (the console's plot).

    Attributes:
        leg: The leg (goal index) being planned.
        cost: Its best cost so far.
        t_s: Wall time since the plan started (s).
    """

    leg: int
    cost: float
    t_s: float


LiveMessage = Telemetry | NewPlan
"""What a running mission streams to its parent."""

_LIVE_TYPES: dict[str, type[Telemetry] | type[NewPlan]] = {"telemetry": Telemetry,
                                                            "plan": NewPlan}


def encode_live(msg: LiveMessage) -> dict[str, Any]:
    """``{"type": "telemetry" | "plan", "data": msg.to_dict()}``."""
    kind = next(k for k, cls in _LIVE_TYPES.items() if isinstance(msg, cls))
    return {"type": kind, "data": msg.to_dict()}


def decode_live(wire: Any) -> LiveMessage:
    """The message ``encode_live`` wrote (InvalidInput names what is wrong)."""
    if not isinstance(wire, dict) or wire.get("type") not in _LIVE_TYPES:
        raise InvalidInput(f"a live mission message needs type 'telemetry' or 'plan', got "
                           f"{wire.get('type') if isinstance(wire, dict) else wire!r}")
    return _LIVE_TYPES[wire["type"]].from_dict(wire.get("data"))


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
        events: Every failure event, recovered or not.
        failure_class: Kind of the event that ended a failed mission, else None.
        plans: Every PlannedPath made, in order (an approved plan first).
        plan_events: One per plan, in order (its reason, and whether it is a re-plan).
        track: Executed truth poses of R in G, downsampled (one per control step).
        config: The config that was run.
        message: Human-readable reason for failed / error status ("" when completed).
        log_path: The MCAP run log, when out_dir was given.
        trace: Per-tick arrays for figures (truth_xyz, estimate_xyz, contacts,
            planned_wheel4_z, ...); not part of to_dict().
    """

    status: str
    metrics: dict[str, Any]
    events: list[FailureReport] = field(default_factory=list)
    failure_class: str | None = None
    plans: list[PlannedPath] = field(default_factory=list)
    plan_events: list[PlanEvent] = field(default_factory=list)
    track: list[Pose] = field(default_factory=list)
    config: MissionConfig | None = None
    message: str = ""
    log_path: Path | None = None
    trace: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``rover mission run --json`` (metrics flattened to the top level)."""
        out: dict[str, Any] = {"status": self.status}
        out.update(self.metrics)
        out["events"] = [e.to_dict() for e in self.events]
        out["failure_class"] = self.failure_class
        out["message"] = self.message
        out["n_plans"] = len(self.plans)
        out["plan_events"] = [e.to_dict() for e in self.plan_events]
        out["config"] = None if self.config is None else self.config.to_dict()
        out["log_path"] = None if self.log_path is None else str(self.log_path)
        return out
