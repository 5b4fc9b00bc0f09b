"""The mission API's types: config, control handle, telemetry and result.

``server.sim.mission.run_mission`` consumes a :class:`MissionConfig` and returns a
:class:`MissionResult`; the API's MissionManager and the campaign runner code to these.
Frames: poses are R in the world frame G (z up); units SI.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from server.autonomy.errors import InvalidInput
from server.autonomy.mode_policy import SINGLE_MODES
from server.autonomy.path import PlannedPath
from server.autonomy.transforms import Pose

MissionStatus = Literal["completed", "failed", "cancelled", "error"]
MAP_KINDS = ("global", "local")
LOCALIZERS = ("slam", "truth")
PLAN_BUDGETS = ("motions", "time")
MOTIONS_PER_PLAN_S = 200
"""Motion checks per second of planning budget (``plan_budget`` "motions"): ABIT* checked
793-1,038 motions in 5 s on site-2 and site-3 queries it did not solve, on the idle 2-core
reference machine (docs/benchmarks.md)."""
PLAN_TIME_CAP_FACTOR = 10.0
"""With a motion budget, a plan still stops after this many times plan_time_s of wall clock
(a very loaded machine); only then does the run depend on machine speed."""


@dataclass
class MissionConfig:
    """One mission: a site, goals and the autonomy options (paper Table I columns).

    Attributes:
        site_id: 1 benign, 2 rough, 3 ridges.
        seed: Seed of the site, the simulator noise and the planner (same seed, same run).
        size_m: Side of the square site (m).
        goals: Goals (x, y) in G (m), visited in order; None uses the site's suggested goals.
        modes: 1 (one mode, ``single_mode``) or 2 (the planner picks the mode per pose).
        single_mode: The mode of a ``modes=1`` mission: "active" (active suspension
            throughout, the paper's single-mode trials; the default) or "passive" (locked
            limbs only; ground that needs active suspension is not traversable).
        map_kind: "global" plans on the prior site map; "local" only on the SLAM local map.
        localizer: "slam" (LiDAR SLAM) or "truth" (simulator ground truth).
        recovery: Back away, mark a keep-out and replan on a snag (paper V future work).
        planner: OMPL planner name (abitstar default).
        plan_time_s: Planner budget per plan (s). With ``plan_budget`` "motions" (the
            default) it is counted in motion checks, ``MOTIONS_PER_PLAN_S`` per second (what
            ABIT* checks per second on the 2-core reference machine), with a wall-clock cap
            of ``PLAN_TIME_CAP_FACTOR`` times it; "time" stops at plan_time_s of wall clock.
        plan_budget: "motions" (same seed, same run on any machine) or "time".
        max_sim_s: Simulated-time limit of the mission (s); past it the mission fails.
        out_dir: Where the MCAP log and the JSON summary go (None: nowhere); the CLI
            adds the figures.
        plan_stop_at_first: End each plan at the planner's first solution. False uses
            the whole budget (better paths).
    """

    site_id: int
    seed: int = 0
    size_m: float = 40.0
    goals: list[tuple[float, float]] | None = None
    modes: int = 2
    single_mode: str = "active"
    map_kind: str = "global"
    localizer: str = "slam"
    recovery: bool = True
    planner: str = "abitstar"
    plan_time_s: float = 5.0
    max_sim_s: float = 1200.0
    out_dir: Path | None = None
    plan_stop_at_first: bool = True
    plan_budget: str = "motions"

    def validate(self) -> None:
        """Raise InvalidInput naming the bad field and its allowed values."""
        if self.modes not in (1, 2):
            raise InvalidInput(f"modes must be 1 or 2, got {self.modes}")
        if self.single_mode not in SINGLE_MODES:
            raise InvalidInput(
                f"single_mode must be one of {SINGLE_MODES} (the mode of a modes=1 mission), "
                f"got {self.single_mode!r}"
            )
        if self.map_kind not in MAP_KINDS:
            raise InvalidInput(f"map_kind must be one of {MAP_KINDS}, got {self.map_kind!r}")
        if self.localizer not in LOCALIZERS:
            raise InvalidInput(f"localizer must be one of {LOCALIZERS}, got {self.localizer!r}")
        if self.plan_budget not in PLAN_BUDGETS:
            raise InvalidInput(f"plan_budget must be one of {PLAN_BUDGETS}, got {self.plan_budget!r}")
        if not self.plan_time_s > 0:
            raise InvalidInput(f"plan_time_s must be > 0 s, got {self.plan_time_s}")
        if not self.max_sim_s > 0:
            raise InvalidInput(f"max_sim_s must be > 0 s, got {self.max_sim_s}")
        if self.goals is not None:
            if len(self.goals) == 0:
                raise InvalidInput("goals is empty: give at least one (x, y) or None")
            for g in self.goals:
                if len(g) != 2 or not all(abs(float(v)) < 1e6 for v in g):
                    raise InvalidInput(f"each goal must be a finite (x, y) in metres, got {g}")
                if not (0.0 <= g[0] <= self.size_m and 0.0 <= g[1] <= self.size_m):
                    raise InvalidInput(
                        f"goal {g} lies outside the site [0, {self.size_m}] m square"
                    )

    def to_dict(self) -> dict[str, Any]:
        return {
            "site_id": self.site_id, "seed": self.seed, "size_m": self.size_m,
            "goals": None if self.goals is None else [list(g) for g in self.goals],
            "modes": self.modes, "single_mode": self.single_mode, "map_kind": self.map_kind, "localizer": self.localizer,
            "recovery": self.recovery, "planner": self.planner,
            "plan_time_s": self.plan_time_s, "max_sim_s": self.max_sim_s,
            "out_dir": None if self.out_dir is None else str(self.out_dir),
            "plan_stop_at_first": self.plan_stop_at_first, "plan_budget": self.plan_budget,
        }


class MissionControl:
    """Thread-safe cancel / pause / resume handle for a running mission.

    The mission loop polls it every control step; on pause or cancel the rover is
    commanded to a stop (zero twist) before the loop waits or ends.
    """

    def __init__(self) -> None:
        self._cancel = threading.Event()
        self._running = threading.Event()
        self._running.set()

    def cancel(self) -> None:
        self._cancel.set()
        self._running.set()  # wake a paused loop so it can end

    def pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    def wait_while_paused(self, timeout_s: float = 0.1) -> None:
        """Block up to timeout_s while paused (returns at once when running)."""
        self._running.wait(timeout_s)


@dataclass
class Telemetry:
    """A snapshot of a running mission (sent ~2 Hz sim time to the console and API).

    Attributes:
        t_s: Sim time (s).
        world_from_rover: Truth pose of R in G.
        estimate: Localizer's pose of R in G.
        tracker_state: "steer" | "drive" | "reached" | "recover" | "plan" | "idle" | "paused".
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
        plans: Every PlannedPath made, in order.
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
        out["config"] = None if self.config is None else self.config.to_dict()
        out["log_path"] = None if self.log_path is None else str(self.log_path)
        return out
