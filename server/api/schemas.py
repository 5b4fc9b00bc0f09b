"""Pydantic models of the REST API (the wire format), kept apart from engine types.

Poses are named fields ``x, y, z, qw, qx, qy, qz`` (m; unit quaternion w, x, y, z) in the
world frame G (z up). Every float a client sends must be finite: NaN and inf get a 422.
The plan and mission options derive from the mission model (``server.mission``): one base,
:class:`PlanOptionsModel`, takes every default and choice from ``PlanOptions`` and
``MissionConfig``; :class:`PlanRequest`, :class:`MissionOptions` and the goal list's Plan
extend it (the template's ``ItemBase`` -> ``ItemCreate``).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from server.mission.choice_types import (
    LocalizerName,
    MapKind,
    ModeCost,
    Modes,
    PlanBudget,
    PlannerName,
    SingleMode,
)
from server.mission.config import MissionConfig
from server.mission.plan_options import PlanOptions

Finite = Annotated[float, Field(allow_inf_nan=False)]
Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-1.0e4, le=1.0e4)]
Angle = Annotated[float, Field(allow_inf_nan=False, ge=-100.0, le=100.0)]
Seed = Annotated[int, Field(ge=0, le=2**31 - 1)]
WireFloat = Annotated[float | None, Field(description="a float; null when it is not finite")]
"""An engine float on the wire (the server sends NaN and inf as null)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PoseModel(BaseModel):
    """An SE(3) pose of the rover frame R in G."""

    x: float
    y: float
    z: float
    qw: float = 1.0
    qx: float = 0.0
    qy: float = 0.0
    qz: float = 0.0


class PointModel(BaseModel):
    x: float
    y: float
    z: float


class StartModel(_Strict):
    """A start pose on the map: position (m) and heading (rad, about z of G)."""

    x: Coordinate
    y: Coordinate
    yaw_rad: Angle = 0.0


class GoalModel(_Strict):
    """A goal: position (m) in G; heading (rad) optional (None: any heading)."""

    x: Coordinate
    y: Coordinate
    yaw_rad: Angle | None = None


class KeepOutRequest(_Strict):
    """A keep-out a plan avoids: a vertical pillar in G (e.g. one the navigator placed, as a
    mission's telemetry shows it); a goal inside it is refused with the nearest reachable point."""

    x: Coordinate
    y: Coordinate
    radius_m: float = Field(..., gt=0.0, le=10.0, description="pillar radius (m)")
    z_top_m: float = Field(..., ge=-1000.0, le=1000.0, description="top of the pillar in G (m)")
    kind: str = Field("", max_length=64, description="what placed it (e.g. hub_snag)")


class PlanOptionsModel(_Strict):
    """How a plan is made; the same options, defaults and meaning in Plan and Execute."""

    planner: PlannerName = PlanOptions.planner
    plan_time_s: Finite = Field(
        default=PlanOptions.plan_time_s,
        description="budget per leg (s), within the server's range; counted as plan_budget says")
    plan_budget: PlanBudget = Field(
        default=PlanOptions.plan_budget,
        description="'motions': plan_time_s x 200 motion checks (same seed, same path on any "
                    "machine; a wall-clock cap of 10 x plan_time_s); 'time': wall-clock seconds")
    modes: Modes = PlanOptions.modes
    single_mode: SingleMode = Field(default=PlanOptions.single_mode,
                                    description="the mode of a modes=1 plan: active suspension "
                                    "throughout, or locked limbs only")
    stop_at_first: bool = Field(default=PlanOptions.stop_at_first,
                                description="end each leg at its first solution")
    mode_cost: ModeCost = Field(default=PlanOptions.mode_cost,
                                description="'fixed': active suspension costs the fixed factor; "
                                "'learned': energy per metre by mode and terrain class")

    def plan_options(self) -> PlanOptions:
        return PlanOptions(**{k: getattr(self, k) for k in PlanOptionsModel.model_fields})


class PlanRequest(PlanOptionsModel):
    """Plan from a start through goals, in order, on a site's map."""

    site_id: int | None = Field(default=None, description="site; default: the server's site")
    start: StartModel | None = Field(default=None, description="default: the site's suggested start")
    goals: list[GoalModel] = Field(..., min_length=1)
    seed: Seed = 0
    keep_outs: list[KeepOutRequest] = Field(
        default_factory=list, max_length=64,
        description="keep-out pillars the plan avoids (a local patch of the map, not a copy)")


class PathPoseModel(BaseModel):
    pose: PoseModel
    mode: Literal["passive", "active"]
    body_z_min_m: float | None
    body_z_max_m: float | None
    contacts_world: list[PointModel] = Field(default_factory=list)


class CostSample(BaseModel):
    t_s: float
    cost: float | None


class PlannedPathModel(BaseModel):
    """A planned SE(3) path: poses with mobility mode and the safe body-height window."""

    id: int | None = Field(default=None, description="stored plan id")
    status: Literal["exact", "approximate", "failed"]
    planner: str
    cost: float | None
    length_m: float | None
    first_solution_s: float | None
    plan_time_s: float | None
    counters: dict[str, int] = Field(default_factory=dict)
    history: list[CostSample] = Field(default_factory=list)
    poses: list[PathPoseModel]
    reason: str = Field(default="", description="why the path is not exact (empty when it is)")


class MissionOptions(PlanOptionsModel):
    """Autonomy options of a mission (the paper's Table I columns)."""

    map_kind: MapKind = MissionConfig.map_kind
    localizer: LocalizerName = MissionConfig.localizer
    recovery: bool = MissionConfig.recovery
    max_sim_s: Annotated[float, Field(allow_inf_nan=False, gt=0.0, le=7200.0)] = \
        MissionConfig.max_sim_s
    seed: Seed | None = Field(default=None, description="default: the server's seed")


class ExecuteOptions(MissionOptions):
    """Execute the shared goal list: the mission's options and the approved plan."""

    plan_id: int | None = Field(
        default=None, ge=1, description="the approved plan to drive (POST /goals/plan's id); "
        "null: the mission plans its first leg itself")


class MissionCreate(_Strict):
    """Create a mission on the server's one rover."""

    site_id: int | None = Field(default=None, description="site; default: the server's site")
    goals: list[GoalModel] | None = Field(
        None, description="goals in order; null: the site's suggested goals")
    options: MissionOptions = Field(default_factory=lambda: MissionOptions())
    plan_id: int | None = Field(
        default=None, ge=1, description="the approved plan to drive (POST /plans's id): the "
        "mission tracks its poses; 409 if the goals or plan options differ from the plan's")
    enqueue: bool = Field(
        False, description="queue behind a running mission instead of answering 409")


class KeepOutModel(BaseModel):
    """A keep-out the navigator placed after a failure: a vertical pillar in G."""

    x: float
    y: float
    radius_m: float
    z_top_m: WireFloat
    kind: str = ""


class TelemetryModel(BaseModel):
    """The latest telemetry of a running mission: ``server.mission.messages.Telemetry`` on the
    wire (tests/api/test_schema_messages.py checks the two agree field by field)."""

    t_s: float
    world_from_rover: PoseModel
    estimate: PoseModel
    tracker_state: str
    waypoint_index: int
    goal_index: int
    mode: str
    speed_mps: WireFloat
    distance_m: WireFloat
    energy_kj_per_m: WireFloat
    failures: int
    recoveries: int
    localization_health: str
    wheel4_contact_z_m: WireFloat
    wheel4_planned_z_m: float | None
    motor_current_max_a: WireFloat
    motor_current_mean_a: WireFloat
    keep_outs: list[KeepOutModel] = Field(default_factory=list)


class PlanEventModel(BaseModel):
    """One plan of a mission with its reason: ``server.mission.messages.PlanEvent`` on the
    wire (tests/api/test_schema_messages.py checks the two agree)."""

    kind: Literal["plan"] = "plan"
    t_s: float
    reason: str = Field(description="a PlanReason value: approved, start, next_goal, off_path, "
                        "local_map, recovery, thermal_hold")
    replan: bool
    goal_index: int
    x: WireFloat
    y: WireFloat


class FailureReportModel(BaseModel):
    """One failure event of a mission: ``server.mission.messages.FailureReport`` on the wire."""

    kind: str
    t_s: float
    x: WireFloat
    y: WireFloat
    wheel: int = -1
    detail: str = ""
    kind_truth: str | None = None


class SharedStateModel(BaseModel):
    """The manager's shared state (``GET /goals/state``): goals, current plan, missions and
    the latest telemetry, each in its message's wire form."""

    goals: list[GoalModel]
    goals_version: int
    plan: PlannedPathModel | None
    plan_version: int
    plan_id: int | None
    plan_events: list[PlanEventModel]
    running_id: int | None
    queued_ids: list[int]
    telemetry: TelemetryModel | None
    telemetry_seq: int
    track_points: int
    last_mission_id: int | None


class MissionModel(BaseModel):
    id: int
    status: Literal["queued", "running", "completed", "failed", "cancelled", "error",
                    "interrupted"]
    site_id: int
    created_s: float
    started_s: float | None
    finished_s: float | None
    request: dict[str, Any]
    detail: str
    failure_class: str | None
    metrics: dict[str, float | None]
    has_report: bool
    report_url: str | None = None
    telemetry: TelemetryModel | None = None


class MissionEvent(BaseModel):
    wall_s: float
    kind: str
    data: dict[str, Any]


class TrackPointModel(BaseModel):
    """One executed pose of R in G as recorded live (sim time ``t_s`` s, metres)."""

    t_s: float | None
    x: float
    y: float
    z: float | None


class GoalListModel(BaseModel):
    """The shared goal list (the console and every client see the same one)."""

    goals: list[GoalModel]
    version: int


class GoalOrder(_Strict):
    order: list[Annotated[int, Field(ge=0, le=1000)]] = Field(
        ..., description="a permutation of the current goal indices")


class SiteModel(BaseModel):
    site_id: int
    name: str
    size_m: float
    seed: int
    map_state: Literal["absent", "building", "ready", "failed"]
    map_detail: str = ""


class MapMetadataModel(BaseModel):
    site_id: int
    state: Literal["absent", "building", "ready", "failed"]
    detail: str = ""
    resolution_m: float | None = None
    shape: list[int] | None = None
    bounds_min: PointModel | None = None
    bounds_max: PointModel | None = None
    metadata: dict[str, Any] = Field(default_factory=dict)


class ElevationModel(BaseModel):
    """Top-surface elevation: heights[i][j] at (x0 + i*res, y0 + j*res); null = unobserved."""

    site_id: int
    x0: float
    y0: float
    resolution_m: float
    nx: int
    ny: int
    heights: list[list[float | None]]


class HealthModel(BaseModel):
    status: Literal["ok"]
    version: str
    site: int
    rover: Literal["idle", "busy"]
    running_mission: int | None
    queued_missions: int
    auth_required: bool
    console_url: str | None


class CampaignCreate(_Strict):
    """Start a campaign: a built-in spec name or a full spec object (see server.campaign)."""

    spec: Literal["smoke", "table1"] | dict[str, Any] = "smoke"
    trials_scale: Annotated[float, Field(allow_inf_nan=False, gt=0.0, le=1.0)] = 1.0
    workers: Annotated[int, Field(ge=1, le=8)] = 2


class CampaignModel(BaseModel):
    id: int
    state: Literal["created", "running", "finished", "failed", "interrupted"]
    name: str
    created_s: float
    finished_s: float | None
    total: int
    done: int = 0
    errors: int = 0
    detail: str = ""
    report_url: str | None = None


class CampaignReport(BaseModel):
    id: int
    state: str
    markdown: str
    files: list[str]


class ErrorModel(BaseModel):
    detail: str
