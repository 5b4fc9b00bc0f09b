"""The Navigator: one mission of goals in order - plan, track, monitor, recover, replan.

It is written against protocols only (RoverIO, a Localizer, a plan function, a mobility
controller and a failure monitor), never against the simulator. One ``step()`` is one
control tick: read the sensors, localize, check for failures (and a thermal hold), run the
handler of the current phase (``NavPhase``), command the joints and step the rover by
``control_dt_s``. Planning blocks the tick (the rover stands still meanwhile). A recovery's
state is one ``RecoveryEpisode``. Frames: poses are R in G (z up); SI units. The
protocols, ``NavigatorParams``, ``NavPhase`` and ``NavTick`` live in ``navigator_types``
and are re-exported here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.ground_below_wheels import GroundBelowWheels, planned_contact_z
from server.autonomy.leg_planning import ReplanWatch, plan_leg, planning_map
from server.autonomy.navigator_types import (
    LOCALIZING,
    TICK_STATES,
    FailureMonitorLike,
    LocalizerLike,
    MobilityLike,
    NavigatorParams,
    NavPhase,
    NavTick,
    PlanFn,
    PlanReason,
)
from server.autonomy.path import Mode, PlannedPath
from server.autonomy.recovery import KeepOut, backoff_for_turn_m
from server.autonomy.recovery_episode import (
    RECOVERABLE,
    SNAG_KINDS,
    STALL_GRACE_S,
    RecoveryEpisode,
    event_kind,
)
from server.autonomy.rover_io import JointCommand, RoverIO, SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.thermal_hold import ThermalHold
from server.autonomy.tracker import PathTracker
from server.autonomy.transforms import Pose

__all__ = ["LOCALIZING", "RECOVERABLE", "SNAG_KINDS", "STALL_GRACE_S", "TICK_STATES",
           "FailureMonitorLike", "LocalizerLike", "MobilityLike", "NavPhase", "NavTick",
           "Navigator", "NavigatorParams", "PlanFn", "PlanReason", "RecoveryEpisode"]


def _health(state: Any) -> str:
    h = getattr(state, "health", "ok")
    return str(getattr(h, "value", h))


@dataclass
class _Tick:
    """One tick's inputs and the motion its handler chose (zero twist unless it drives)."""

    frame: SensorFrame
    pose: Pose
    t: float
    vx: float = 0.0
    wz: float = 0.0
    mode: Mode = Mode.PASSIVE
    window: tuple[float, float] | None = None
    waypoint_index: int = 0
    nearest_index: int = 0
    new_plan: PlannedPath | None = None
    plan_reason: PlanReason | None = None  # why new_plan was made
    plan_s: float = 0.0  # wall time spent planning (kept out of timings_s["control"])


_HANDLER_ORDER = (NavPhase.WAIT_MAP, NavPhase.PLAN, NavPhase.TRACK, NavPhase.BACKING,
                  NavPhase.STOP)
"""The order in which a tick offers the handlers. A phase entered from one earlier in this
order is handled in the same tick (the first local map -> plan -> track; a failed replan in
a recovery -> back away further); STOP -> BACKING and TRACK -> PLAN wait for the next."""


class Navigator:
    """Drives one mission; see the module docstring. Call step() until ``status``.

    Public state: ``phase`` (NavPhase), ``status`` (None, then "completed" | "failed" |
    "cancelled"), ``failure_class`` and ``message``; ``goal_index``, ``plans``, ``events``,
    ``keep_outs``, ``recoveries``, ``failures``, ``plan_wall_s`` and ``timings_s`` so far;
    ``episode``, the RecoveryEpisode under way (or None).

    With an ``approved_plan`` (one exact path through every goal, on the global map) the
    Navigator tracks it from the first tick and plans only when that path is left behind:
    a failure (recovery), a large deviation (off path) or a thermal hold; every plan it
    makes is reported with its :class:`PlanReason` (``NavTick.plan_reason``).
    """

    def __init__(self, spec: RoverSpec, rover: RoverIO, localizer: LocalizerLike,
                 plan_fn: PlanFn, mobility: MobilityLike, goals: Sequence[tuple[float, float]],
                 global_map: Any = None, failure_monitor: FailureMonitorLike | None = None,
                 params: NavigatorParams | None = None,
                 approved_plan: PlannedPath | None = None) -> None:
        self.params = params or NavigatorParams()
        self.params.validate()
        if not goals:
            raise InvalidInput("a mission needs at least one goal (x, y)")
        if self.params.map_kind == "global" and global_map is None:
            raise InvalidInput("map_kind 'global' needs a global_map; pass one or use 'local'")
        self.spec, self.rover, self.localizer, self.plan_fn = spec, rover, localizer, plan_fn
        self.mobility, self.monitor, self.global_map = mobility, failure_monitor, global_map
        self.goals = [(float(g[0]), float(g[1])) for g in goals]
        self.tracker = PathTracker(spec, self.params.tracker)
        self.goal_index = 0
        self.phase = NavPhase.WAIT_MAP if self.params.map_kind == "local" else NavPhase.PLAN
        self.status: str | None = None  # "completed" | "failed" | "cancelled" once finished
        self.failure_class: str | None = None
        self.message = ""
        self.plans: list[PlannedPath] = []
        self.events: list[Any] = []
        self.keep_outs: list[KeepOut] = []
        self.recoveries = 0
        self.failures = 0
        self.plan_wall_s = 0.0
        self.timings_s: dict[str, float] = {"localize": 0.0, "monitor": 0.0, "plan": 0.0,
                                            "control": 0.0, "rover": 0.0}
        self.episode: RecoveryEpisode | None = None
        rp = self.params.recovery
        self.thermal = ThermalHold(spec.thermal.limit_c, rp.thermal_hold if rp.enabled else
                                   replace(rp.thermal_hold, enabled=False))
        # The global map's ground under each wheel, for the monitor's collapse check.
        self._ground = GroundBelowWheels(global_map, spec) if \
            self.params.map_kind == "global" and hasattr(global_map, "elevation") else None
        self._progress = ReplanWatch()
        self._track_xy: list[np.ndarray] = []  # executed track, 5 cm apart (G, m)
        self._last_xy: np.ndarray | None = None
        self._t0: float | None = None  # the first tick's time (s)
        self._lost_since: float | None = None
        self._next_map_check_s = 0.0
        self._last_cmd: tuple[float, float, Mode] = (0.0, 0.0, Mode.PASSIVE)
        self._last_motion_t = -math.inf  # last time a non-zero twist was commanded (s)
        self._cool_from = NavPhase.PLAN  # the phase a thermal hold interrupted
        self._handlers: dict[NavPhase, Callable[[_Tick], None]] = {
            NavPhase.WAIT_MAP: self._on_wait_map, NavPhase.PLAN: self._on_plan,
            NavPhase.TRACK: self._on_track, NavPhase.BACKING: self._on_backing,
            NavPhase.STOP: self._on_stop}
        self._plan_reason = PlanReason.START  # why the next plan is made
        self._on_approved = False  # tracking the approved path through every goal
        self._announce: PlannedPath | None = None  # the approved plan, reported on tick 1
        if approved_plan is not None:
            self._start_on(approved_plan)

    def _start_on(self, path: PlannedPath) -> None:
        """Track the operator's approved path (through every goal) from the first tick."""
        if self.params.map_kind != "global":
            raise InvalidInput("an approved plan runs on the global map only: use map_kind "
                               "'global', or drop the plan to let a local-only mission plan")
        if path.status != "exact" or not path.poses:
            raise InvalidInput(f"the approved plan has status {path.status!r} and "
                               f"{len(path.poses)} poses; only an exact plan can be executed: "
                               "plan again")
        end = path.poses[-1].pose
        gx, gy = self.goals[-1]
        if math.hypot(end.x - gx, end.y - gy) > self.params.goal_tolerance_m:
            raise InvalidInput(f"the approved plan ends at ({end.x:.2f}, {end.y:.2f}) m, not at "
                               f"the last goal ({gx:.2f}, {gy:.2f}) m: plan again")
        self.plans.append(path)
        self.plan_wall_s += float(path.plan_time_s)
        self.tracker.set_path(path)
        self.phase, self._on_approved, self._announce = NavPhase.TRACK, True, path

    # ------------------------------------------------------------ the tick
    def step(self) -> NavTick:
        """One control tick (see module docstring); a finished navigator holds still."""
        tm = self.timings_s
        c0 = time.perf_counter()
        frame = self.rover.read()
        c1 = time.perf_counter()
        state = self.localizer.update(frame)
        c2 = time.perf_counter()
        tm["localize"] += c2 - c1
        tick = _Tick(frame, state.world_from_rover, float(frame.t_s), new_plan=self._announce)
        if self._announce is not None:
            tick.plan_reason, self._announce = PlanReason.APPROVED, None
        health = _health(state)
        self._record_track(tick.pose, tick.t)
        events = [] if self.monitor is None else list(self.monitor.update(
            frame, tick.pose, commanded_vx_mps=self._last_cmd[0],
            commanded_wz_rad_s=self._last_cmd[1], mode=self._last_cmd[2],
            mapped_contact_z=self._mapped_contact_z(tick.pose)))
        c3 = time.perf_counter()
        tm["monitor"] += c3 - c2
        if self.status is None:
            self.events.extend(events)
            self._watch_localization(health, tick.t)
            self._handle_events(events, tick.pose, tick.t)
            self._thermal_step(frame, tick.t)
        lost = health == "lost" and self.status is None
        if not lost:  # else hold still until the localizer recovers or times out
            for phase in _HANDLER_ORDER:
                if self.status is None and self.phase is phase:
                    self._handlers[phase](tick)
        if self.status is not None:
            tick.vx = tick.wz = 0.0
        self.rover.command(self._hold_joints(frame) if self.phase is NavPhase.COOL else
                           self.mobility.update(frame, tick.vx, tick.wz, tick.mode, tick.window,
                                                self.params.control_dt_s))
        self._last_cmd = (tick.vx, tick.wz, tick.mode)
        if tick.vx != 0.0 or tick.wz != 0.0:
            self._last_motion_t = tick.t
        c5 = time.perf_counter()
        tm["control"] += c5 - c3 - tick.plan_s
        self.rover.step(self.params.control_dt_s)
        tm["rover"] += time.perf_counter() - c5 + (c1 - c0)  # sim step and sensor read
        shown = self.tracker.state.value if self.phase is NavPhase.TRACK else self.phase.value
        return NavTick(tick.t, frame, tick.pose, health, LOCALIZING if lost else shown,
                       self.goal_index, tick.waypoint_index, tick.nearest_index, tick.mode,
                       tick.vx, tick.wz, events, tick.new_plan, tick.plan_reason)

    def _record_track(self, pose: Pose, t: float) -> None:
        """Odometry bookkeeping: the distance on this plan and the executed track."""
        if self._t0 is None:
            self._t0 = t
        xy = np.array([pose.x, pose.y])
        if self._last_xy is not None:
            self._progress.dist_since_plan_m += float(np.linalg.norm(xy - self._last_xy))
        self._last_xy = xy
        if not self._track_xy or np.linalg.norm(xy - self._track_xy[-1]) >= 0.05:
            self._track_xy.append(xy)

    def _watch_localization(self, health: str, t: float) -> None:
        """End the trial once localization has been lost for ``lost_timeout_s``."""
        if health != "lost":
            self._lost_since = None
            return
        self._lost_since = t if self._lost_since is None else self._lost_since
        if t - self._lost_since >= self.params.lost_timeout_s:
            self._fail("localization_lost", f"localization lost for {self.params.lost_timeout_s} s")

    def _hold_joints(self, frame: SensorFrame) -> JointCommand:
        """The thermal hold's command: every joint held at this tick's angle.

        A compliant hold, so a joint jammed at its current limit yields and unloads. Holding
        the angles of the hold's start instead kept a hip loaded and seed 7 (site 3)
        overheated again in the hold.
        """
        q = np.asarray(frame.joint_positions_rad, dtype=float)
        return JointCommand(steer_angles_rad=q[:, 3].copy(), wheel_speeds_rad_s=np.zeros(4),
                            limb_positions_rad=q[:, :3].copy())

    # -------------------------------------------------------- the handlers
    def _on_wait_map(self, tick: _Tick) -> None:
        """Local-only: poll (1 Hz: building it costs) for the first local map."""
        if tick.t < self._next_map_check_s:
            return
        self._next_map_check_s = tick.t + 1.0
        wait_s = self.params.map_wait_s
        if self.localizer.local_map() is not None:
            self._replan(PlanReason.START)
        elif self._t0 is not None and tick.t - self._t0 > wait_s:
            self._fail("planning", f"no local map after waiting {wait_s} s: is the LiDAR running?")

    def _on_plan(self, tick: _Tick) -> None:
        """Plan to the current goal; on success track it, else retry, back away or fail."""
        pr, rp = self._progress, self.params.recovery
        if tick.t < pr.retry_t_s:
            return
        c4 = time.perf_counter()
        new_plan = self._plan(tick.pose)
        tick.plan_s = time.perf_counter() - c4
        self.timings_s["plan"] += tick.plan_s
        ep = self.episode
        if new_plan is None and ep is not None and ep.extra_backoffs < rp.max_extra_backoffs:
            # No path from where the back-off ended: back away further along the track.
            ep.extra_backoffs += 1
            self._back_away(ep, tick, rp.backoff_m)
        elif new_plan is None:
            pr.failures += 1
            pr.retry_t_s = tick.t + self.params.plan_retry_wait_s  # let the local map grow
            if pr.failures >= self.params.max_plan_failures:
                self._fail("planning" if ep is None else ep.kind,
                          f"no path to goal {self.goal_index + 1} of {len(self.goals)}: "
                          f"{self.message}")
        else:
            if ep is not None:
                self.recoveries += 1
                self.episode = None
            tick.new_plan, tick.plan_reason, self._on_approved = new_plan, self._plan_reason, False
            self.plans.append(new_plan)
            self.tracker.set_path(new_plan)
            pr.failures, pr.dist_since_plan_m, pr.path_approach_m = 0, 0.0, math.inf
            self.phase = NavPhase.TRACK

    def _on_track(self, tick: _Tick) -> None:
        """Follow the plan; at its end take the next goal (or finish), or replan."""
        p = self.params
        cmd = self.tracker.update(tick.pose)
        tick.vx, tick.wz, tick.mode, tick.window = cmd.vx_mps, cmd.wz_rad_s, cmd.mode, \
            cmd.body_z_window
        tick.waypoint_index, tick.nearest_index = cmd.waypoint_index, cmd.nearest_index
        if self._goal_reached(tick.pose) or cmd.done:
            if self._goal_reached(tick.pose) or self._path_ends_at_goal(p):
                # The approved path's end is the last goal (checked in _start_on).
                self.goal_index = len(self.goals) if self._on_approved and cmd.done \
                    else self.goal_index + 1
                if self.goal_index >= len(self.goals):
                    self.status, self.phase = "completed", NavPhase.DONE
                    self.tracker.clear()
                    tick.vx = tick.wz = 0.0
                elif not self._on_approved:
                    self._replan(PlanReason.NEXT_GOAL)
                    tick.vx = tick.wz = 0.0
                # else: the approved path goes on through the next goal: keep driving
            else:
                self._replan(PlanReason.LOCAL_MAP)  # a sub-goal / end of a partial path
                tick.vx = tick.wz = 0.0
        elif p.map_kind == "local" and self._progress.dist_since_plan_m >= p.replan_every_m:
            self._replan(PlanReason.LOCAL_MAP)
        elif self._off_path(tick.pose):
            self._replan(PlanReason.OFF_PATH)

    def _on_stop(self, tick: _Tick) -> None:
        """Recovery: stand still for stop_s, then mark the spot and back away."""
        ep, rp = self._episode(), self.params.recovery
        if ep.stop_over(tick.t, rp):
            # The keep-out goes at the offending wheel; the back-off is long enough for a
            # turn on the spot clear of it.
            keep_out = ep.mark_spot(self.spec, rp, self.keep_outs)
            self._back_away(ep, tick, backoff_for_turn_m(self.spec, rp, ep.pose, keep_out))
        tick.vx, tick.wz, tick.mode = 0.0, 0.0, Mode.ACTIVE

    def _on_backing(self, tick: _Tick) -> None:
        """Recovery: reverse along the track; then place the keep-out and replan."""
        ep = self._episode()
        backaway = ep.backaway
        assert backaway is not None
        vx, wz, st = backaway.update(tick.pose, tick.t)
        if st == "failed":
            # Wedged: mark the spot anyway and let the planner look for a way out from
            # here; the plan-failure budget then ends the trial if there is none.
            self.message = (f"back-off stalled after {backaway.displacement_m:.2f} m of "
                            f"{backaway.distance_m:.2f} m")
        if st in ("done", "failed"):
            keep_out = ep.take_keep_out()
            if keep_out is not None:
                self.keep_outs.append(keep_out)  # full size; see _plan
            self._reset_parts()
            self._replan(PlanReason.RECOVERY)
        tick.vx, tick.wz, tick.mode = vx, wz, Mode.ACTIVE

    # ------------------------------------------------- events and recovery
    def _handle_events(self, events: list[Any], pose: Pose, t: float) -> None:
        """Fail on an event recovery does not handle; start an episode on one it does."""
        rp = self.params.recovery
        for ev in events:
            kind = event_kind(ev)
            if self.phase in (NavPhase.STOP, NavPhase.BACKING) and kind in RECOVERABLE:
                continue  # expected while backing off the snag
            if kind in RECOVERABLE and t - self._last_motion_t > STALL_GRACE_S:
                continue  # a "stall" while commanded to stand still is no traverse failure
            if kind not in RECOVERABLE or not rp.enabled or self.recoveries >= rp.max_recoveries:
                why = "recovery off" if kind in RECOVERABLE and not rp.enabled else (
                    "recovery retries exhausted" if kind in RECOVERABLE else "not recoverable")
                self._fail(kind, f"{kind} at ({pose.x:.2f}, {pose.y:.2f}) m, t={t:.1f} s: {why}")
                return
            if self.phase in (NavPhase.TRACK, NavPhase.PLAN):
                self.episode = RecoveryEpisode(
                    event=ev, pose=pose, vx_mps=self._last_cmd[0], wz_rad_s=self._last_cmd[1],
                    track_xy=np.array(self._track_xy[:-1]).reshape(-1, 2), stop_t0_s=t)
                self.phase = NavPhase.STOP
                self.tracker.clear()
                return

    def _episode(self) -> RecoveryEpisode:
        if self.episode is None:
            raise RuntimeError(f"phase {self.phase.value} without a recovery episode")
        return self.episode

    def _back_away(self, ep: RecoveryEpisode, tick: _Tick, distance_m: float) -> None:
        ep.back_away(tick.pose, tick.t, self.params.recovery, self.spec.turn_rate_rad_s,
                     distance_m)
        self.phase = NavPhase.BACKING

    def _thermal_step(self, frame: SensorFrame, t: float) -> None:
        """Enter or leave a thermal hold (phase COOL; the rover stands with its limbs held
        where they are). A hold while tracking or planning ends in a re-plan from where the
        rover stands; one in a recovery goes on with it, its clocks moved on by the hold."""
        if self.phase is NavPhase.DONE:
            return
        _, change = self.thermal.update(frame.winding_temps_c, t)
        if change == "start":
            self._cool_from, self.phase = self.phase, NavPhase.COOL
            self.tracker.clear()
            self._reset_parts()
        elif change == "end":
            held = t - self.thermal.since_s
            ep = self.episode
            if self._cool_from is NavPhase.BACKING and ep is not None and ep.backaway is not None:
                ep.backaway.shift_clock(held)
            elif self._cool_from is NavPhase.STOP and ep is not None:
                ep.stop_t0_s += held
            if self._cool_from in (NavPhase.STOP, NavPhase.BACKING, NavPhase.WAIT_MAP,
                                   NavPhase.PLAN):
                self.phase = self._cool_from  # a pending plan keeps its reason
            else:
                self._replan(PlanReason.THERMAL_HOLD)
            self._reset_parts()

    def _reset_parts(self) -> None:
        """Forget the monitor's stall history and the controller's integrated limb targets."""
        for part in (self.monitor, self.mobility):
            reset = getattr(part, "reset", None)
            if callable(reset):
                reset()

    # ------------------------------------------------------------ planning
    def _planning_map(self, pose: Pose) -> Any:
        return planning_map(self.params, self.global_map, self.localizer, pose, self.spec)

    def _plan(self, pose: Pose) -> PlannedPath | None:
        """Plan from pose to the current goal (``plan_leg``); None (and why) if none."""
        leg = plan_leg(self.plan_fn, self._planning_map(pose), pose,
                       self.goals[self.goal_index], self.keep_outs, self.params, self.spec)
        self.plan_wall_s += leg.plan_wall_s
        if leg.path is None:
            self.message = leg.message
        return leg.path

    def _mapped_contact_z(self, pose: Pose) -> np.ndarray | None:
        """The map's wheel-contact heights where the rover is (G, m), or None: with a global
        TerrainMap the lowest mapped ground near each wheel (GroundBelowWheels, valid off
        the path too), else the planned contacts at the nearest path pose while tracking."""
        if self._ground is not None:
            return self._ground.contact_z(pose)
        path = self.tracker.path
        if self.phase is not NavPhase.TRACK or path is None or not path.poses:
            return None
        return planned_contact_z(path, self.tracker.path_xy, pose)

    def _goal_reached(self, pose: Pose) -> bool:
        """The estimate is within ``arrival_radius_m`` of the current goal."""
        g = self.goals[self.goal_index]
        return math.hypot(pose.x - g[0], pose.y - g[1]) <= self.params.arrival_radius_m

    def _path_ends_at_goal(self, p: NavigatorParams) -> bool:
        """The path just driven to its end leads to the current goal: an exact plan on the
        global map, or one whose last pose is within ``goal_tolerance_m`` of the goal (the
        planner may end at the nearest pose that settles, short of ``arrival_radius_m``)."""
        path = self.plans[-1]
        if p.map_kind == "global" and path.status == "exact":
            return True
        g, end = self.goals[self.goal_index], path.poses[-1].pose
        return math.hypot(end.x - g[0], end.y - g[1]) <= p.goal_tolerance_m

    def _off_path(self, pose: Pose) -> bool:
        """R strayed ``off_path_replan_m`` from the path (``ReplanWatch.off_path``)."""
        if self.tracker.path is None:
            return False
        return self._progress.off_path(self.tracker.path_xy, pose, self.params.off_path_replan_m)

    def _replan(self, reason: PlanReason) -> None:
        """Leave the tracked path: plan again (for ``reason``) from the next handler on."""
        self.phase, self._plan_reason = NavPhase.PLAN, reason

    def _fail(self, kind: str, message: str) -> None:
        self.status, self.failure_class, self.message = "failed", kind, message
        self.failures += 1
        self.phase = NavPhase.DONE
        self.tracker.clear()

    # ------------------------------------------------------- from outside
    def fail(self, kind: str, message: str) -> None:
        """End the mission as failed with ``kind`` (e.g. a supervisor's "timeout"); the
        caller then calls stop_rover. No effect once the mission has ended."""
        if self.status is None:
            self._fail(kind, message)

    def stop_rover(self, settle_s: float = 1.0) -> None:
        """Command a zero twist and step for settle_s so the rover comes to rest."""
        for _ in range(max(1, int(round(settle_s / self.params.control_dt_s)))):
            frame = self.rover.read()
            self.localizer.update(frame)
            self.rover.command(self.mobility.update(frame, 0.0, 0.0, Mode.ACTIVE, None,
                                                    self.params.control_dt_s))
            self.rover.step(self.params.control_dt_s)

    def resume(self, localizer: LocalizerLike | None = None) -> None:
        """Go on after a failed end, toward the same goal, as after an operator freed the
        rover (``server.mission.intervention``): status, phase, tracker, recovery episode,
        plan progress and failure monitor start afresh; ``failures``, ``events``, ``plans``,
        ``keep_outs`` and the goal index are kept. ``localizer`` replaces the old one (one
        re-initialised where the rover was set down). No effect unless the mission failed.
        """
        if self.status != "failed":
            return
        if localizer is not None:
            self.localizer = localizer
        self.status, self.failure_class, self.message = None, None, ""
        self.phase = NavPhase.WAIT_MAP if self.params.map_kind == "local" else NavPhase.PLAN
        self._plan_reason = PlanReason.START
        self.tracker.clear()
        self.episode = None
        self._progress = ReplanWatch()
        self._lost_since = None
        self._on_approved = False
        self._last_cmd = (0.0, 0.0, Mode.PASSIVE)
        if self.monitor is not None and hasattr(self.monitor, "reset"):
            self.monitor.reset()

    def cancel(self) -> None:
        """End the mission now (the caller then calls stop_rover)."""
        if self.status is None:
            self.status, self.phase, self.message = "cancelled", NavPhase.DONE, "cancelled"
            self.tracker.clear()
