"""The Navigator: one mission of goals in order - plan, track, monitor, recover, replan.

It is written against protocols only (RoverIO, a Localizer, a plan function, a mobility
controller and a failure monitor), never against the simulator. One ``step()`` is one
control tick: read the sensors, localize, check for failures, advance the tracker or the
recovery, command the joints and step the rover by ``control_dt_s``. Planning blocks
the tick (the rover stands still meanwhile). Frames: poses are R in G (z up); SI units.
The protocols, ``NavigatorParams`` and ``NavTick`` live in ``navigator_types`` and are
re-exported here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from server.autonomy.errors import EuropaNavError, InvalidInput
from server.autonomy.ground_below_wheels import GroundBelowWheels
from server.autonomy.local_goal import local_subgoals
from server.autonomy.navigator_types import (
    FailureMonitorLike,
    LocalizerLike,
    MobilityLike,
    NavigatorParams,
    NavTick,
    PlanFn,
    PlanReason,
)
from server.autonomy.path import Mode, PlannedPath
from server.autonomy.recovery import (
    BackAway,
    KeepOut,
    backoff_for_turn_m,
    clear_of_rover,
    keep_out_at_wheel,
)
from server.autonomy.rover_io import JointCommand, RoverIO, SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.stance_ground import fill_stance_ground
from server.autonomy.thermal_hold import ThermalHold
from server.autonomy.tracker import PathTracker
from server.autonomy.transforms import Pose, wrap_angle

__all__ = ["RECOVERABLE", "SNAG_KINDS", "STALL_GRACE_S", "FailureMonitorLike", "LocalizerLike",
           "MobilityLike", "NavTick", "Navigator", "NavigatorParams", "PlanFn", "PlanReason"]

RECOVERABLE = frozenset({"hub_snag", "overhang_stuck", "no_progress", "limb_saturation",
                         "collapse"})
"""Failure kinds recovery handles (a stuck wheel, a snagged hub, a wheel through a crust:
back out along the track and plan round the spot); others end the trial. Without recovery
each of them ends the trial, as in the paper."""

SNAG_KINDS = RECOVERABLE - {"collapse"}
"""The snags: a hub or wheel stuck (not the crust giving way). Issue 6's recovery must-show
counts the no-recovery runs that end on one of these."""


STALL_GRACE_S = 1.0
"""Stall-type events (RECOVERABLE) are ignored when no motion was commanded for this long."""


def _kind(event: Any) -> str:
    k = getattr(event, "kind", event)
    return str(getattr(k, "value", k))


def _health(state: Any) -> str:
    h = getattr(state, "health", "ok")
    return str(getattr(h, "value", h))


class Navigator:
    """Drives one mission; see the module docstring. Call step() until ``status``.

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
        self.phase = "wait_map" if self.params.map_kind == "local" else "plan"
        self.status: str | None = None  # "completed" | "failed" once finished
        self.failure_class: str | None = None
        self.message = ""
        self.plans: list[PlannedPath] = []
        self.events: list[Any] = []
        self.keep_outs: list[KeepOut] = []
        self.recoveries = 0
        self.failures = 0
        self.plan_wall_s = 0.0
        self._track_xy: list[np.ndarray] = []
        self._backaway: BackAway | None = None
        self._recover_t0 = 0.0
        self._pending_event: Any = None
        self._event_pose: Pose | None = None
        self._event_cmd = (0.0, 0.0)
        self._pending_keep_out: KeepOut | None = None
        self._track_at_event = np.zeros((0, 2))  # executed track before the event (G, m)
        self._extra_backoffs = 0  # further back-offs after failed replans, this event
        # The global map's ground under each wheel, for the monitor's collapse check.
        self._ground = GroundBelowWheels(global_map, spec) if \
            self.params.map_kind == "global" and hasattr(global_map, "elevation") else None
        self._plan_failures = 0
        self._dist_since_plan = 0.0
        self._path_approach_m = math.inf  # closest R has come to the current path (m)
        self._last_xy: np.ndarray | None = None
        self._lost_since: float | None = None
        self._t0: float | None = None
        self.timings_s: dict[str, float] = {"localize": 0.0, "monitor": 0.0, "plan": 0.0,
                                            "control": 0.0, "rover": 0.0}
        self._next_map_check_s = 0.0
        self._last_cmd: tuple[float, float, Mode] = (0.0, 0.0, Mode.PASSIVE)
        self._plan_retry_t = -math.inf
        self._last_motion_t = -math.inf  # last time a non-zero twist was commanded (s)
        rp = self.params.recovery
        self.thermal = ThermalHold(spec.thermal.limit_c, rp.thermal_hold if rp.enabled else
                                   replace(rp.thermal_hold, enabled=False))
        self._cool_from = ""  # the phase a thermal hold interrupted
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
        self.phase, self._on_approved, self._announce = "track", True, path

    def _replan(self, reason: PlanReason) -> None:
        """Leave the tracked path: plan again (for ``reason``) at the next tick."""
        self.phase, self._plan_reason = "plan", reason

    def fail(self, kind: str, message: str) -> None:
        """End the mission as failed with ``kind`` (e.g. a supervisor's "timeout"); the
        caller then calls stop_rover. No effect once the mission has ended."""
        if self.status is None:
            self._fail(kind, message)

    # ----------------------------------------------------------------- helpers
    def _fail(self, kind: str, message: str) -> None:
        self.status, self.failure_class, self.message = "failed", kind, message
        self.failures += 1
        self.phase = "done"
        self.tracker.clear()

    def _planning_map(self, pose: Pose) -> Any:
        """The global map, or the local map with the stance ground in the LiDAR's blind disk."""
        if self.params.map_kind == "global":
            return self.global_map
        local = self.localizer.local_map()
        return None if local is None else fill_stance_ground(local, pose, self.spec)

    def _plan(self, pose: Pose) -> PlannedPath | None:
        """Plan from pose to the current goal (local-only: to a sub-goal); None if none."""
        goal = self.goals[self.goal_index]
        start = (pose.x, pose.y, pose.yaw)
        tmap = self._planning_map(pose)
        if self.params.map_kind == "local":
            targets = local_subgoals(tmap, start, goal, self.params.local_goal)
        else:
            targets = [goal]
        last_err = "no reachable sub-goal on the local map"
        rp = self.params.recovery
        # Keep-outs are kept at full size; each plan sees them shrunk (or dropped) to stay
        # off the rover where it stands (a pillar under the wheels: no settleable start).
        cleared = (clear_of_rover(self.spec, k, pose, rp.clear_margin_m, rp.min_keep_out_radius_m)
                   for k in self.keep_outs)
        keep_outs = tuple(k for k in cleared if k is not None)
        for target in targets:
            try:
                path = self.plan_fn(tmap, start, target, keep_outs)
            except EuropaNavError as exc:
                last_err = f"{type(exc).__name__}: {exc}"
                continue
            self.plan_wall_s += float(path.plan_time_s)
            if path.poses and path.status == "approximate" and self.params.map_kind == "local":
                end = path.poses[-1].pose
                if math.hypot(end.x - start[0], end.y - start[1]) < self.params.goal_tolerance_m:
                    last_err = f"partial path to {target} makes no progress"
                    continue
                return path
            if path.poses and path.status == "exact":
                return path
            last_err = f"planner returned status {path.status!r} to {target}"
        self.message = last_err
        return None

    def _mapped_contact_z(self, pose: Pose) -> np.ndarray | None:
        """The map's wheel-contact heights where the rover is (G, m), or None.

        With a global TerrainMap: the lowest mapped ground near each wheel's own position
        (GroundBelowWheels), valid off the path too (a detour, a back-off). Otherwise the
        planned (map-settled) contacts at the path pose nearest the rover: nearest in xy,
        then in yaw among the poses at that spot (a turn on the spot holds many poses at
        one xy, each with its own contacts).
        """
        if self._ground is not None:
            return self._ground.contact_z(pose)
        path = self.tracker.path
        if self.phase != "track" or path is None or not path.poses:
            return None
        d = np.linalg.norm(self.tracker.path_xy - [pose.x, pose.y], axis=1)
        near = np.flatnonzero(d <= d.min() + 0.05)
        yaws = np.array([path.poses[int(k)].pose.yaw for k in near])
        i = int(near[int(np.argmin(np.abs(wrap_angle(yaws - pose.yaw))))])
        return np.asarray(path.poses[i].contacts_world, dtype=float)[:, 2]

    def _goal_reached(self, pose: Pose) -> bool:
        g = self.goals[self.goal_index]
        return math.hypot(pose.x - g[0], pose.y - g[1]) <= self.params.goal_tolerance_m

    def _off_path(self, pose: Pose) -> bool:
        """R is ``off_path_replan_m`` farther from the path than it has come to it.

        A plan may start away from R (at the nearest settleable pose when R's own pose does
        not settle on the map, e.g. inside the LiDAR's blind disk on a local-only map); the
        tracker drives there first. So the allowance is measured from the closest approach
        to the path since it was planned, not from the path itself.
        """
        path = self.tracker.path
        if path is None:
            return False
        xy = self.tracker.path_xy
        d = float(np.min(np.linalg.norm(xy - [pose.x, pose.y], axis=1)))
        self._path_approach_m = min(self._path_approach_m, d)
        return d > self._path_approach_m + self.params.off_path_replan_m

    # -------------------------------------------------------------- the tick
    def step(self) -> NavTick:
        """One control tick (see module docstring); a finished navigator holds still."""
        p = self.params
        tm = self.timings_s
        c0 = time.perf_counter()
        frame = self.rover.read()
        c1 = time.perf_counter()
        state = self.localizer.update(frame)
        c2 = time.perf_counter()
        tm["localize"] += c2 - c1
        pose: Pose = state.world_from_rover
        health = _health(state)
        t = float(frame.t_s)
        if self._t0 is None:
            self._t0 = t
        xy = np.array([pose.x, pose.y])
        if self._last_xy is not None:
            self._dist_since_plan += float(np.linalg.norm(xy - self._last_xy))
        self._last_xy = xy
        if not self._track_xy or np.linalg.norm(xy - self._track_xy[-1]) >= 0.05:
            self._track_xy.append(xy)
        events = [] if self.monitor is None else list(self.monitor.update(
            frame, pose, commanded_vx_mps=self._last_cmd[0], commanded_wz_rad_s=self._last_cmd[1],
            mode=self._last_cmd[2], mapped_contact_z=self._mapped_contact_z(pose)))
        c3 = time.perf_counter()
        tm["monitor"] += c3 - c2
        new_plan, self._announce = self._announce, None
        plan_reason = None if new_plan is None else PlanReason.APPROVED
        vx = wz = 0.0
        mode, window = Mode.PASSIVE, None
        wp = near = 0
        if self.status is None:
            self.events.extend(events)
            if health == "lost":
                self._lost_since = t if self._lost_since is None else self._lost_since
                if t - self._lost_since >= p.lost_timeout_s:
                    self._fail("localization_lost", f"localization lost for {p.lost_timeout_s} s")
            else:
                self._lost_since = None
            self._handle_events(events, pose, t)
            self._thermal_step(frame, t)
        lost = health == "lost" and self.status is None
        if lost:
            pass  # hold still (zero twist below) until the localizer recovers or times out
        elif self.status is None and self.phase == "wait_map" and t >= self._next_map_check_s:
            self._next_map_check_s = t + 1.0  # building the local map costs: poll at 1 Hz
            if self.localizer.local_map() is not None:
                self._replan(PlanReason.START)
            elif t - self._t0 > p.map_wait_s:
                self._fail("planning", "no local map after waiting "
                           f"{p.map_wait_s} s: is the LiDAR running?")
        if not lost and self.status is None and self.phase == "plan" and t >= self._plan_retry_t:
            c4 = time.perf_counter()
            new_plan = self._plan(pose)
            tm["plan"] += time.perf_counter() - c4
            c3 += time.perf_counter() - c4  # keep planning out of "control"
            recovering = self._pending_event is not None
            if new_plan is None and recovering and \
                    self._extra_backoffs < p.recovery.max_extra_backoffs:
                # No path from where the back-off ended: back away further along the track.
                self._extra_backoffs += 1
                self._start_backaway(pose, t, p.recovery.backoff_m)
            elif new_plan is None:
                self._plan_failures += 1
                self._plan_retry_t = t + p.plan_retry_wait_s  # let the local map grow
                if self._plan_failures >= p.max_plan_failures:
                    kind = _kind(self._pending_event) if recovering else "planning"
                    self._fail(kind, f"no path to goal {self.goal_index + 1} of {len(self.goals)}: "
                                     f"{self.message}")
            else:
                if self._pending_event is not None:
                    self.recoveries += 1
                    self._pending_event = None
                self._plan_failures = 0
                plan_reason, self._on_approved = self._plan_reason, False
                self.plans.append(new_plan)
                self.tracker.set_path(new_plan)
                self._dist_since_plan = 0.0
                self._path_approach_m = math.inf
                self.phase = "track"
        if not lost and self.status is None and self.phase == "track":
            cmd = self.tracker.update(pose)
            vx, wz, mode, window = cmd.vx_mps, cmd.wz_rad_s, cmd.mode, cmd.body_z_window
            wp, near = cmd.waypoint_index, cmd.nearest_index
            if self._goal_reached(pose) or cmd.done:
                if self._goal_reached(pose) or (p.map_kind == "global" and
                                                self.plans[-1].status == "exact"):
                    # The approved path's end is the last goal (checked in _start_on).
                    self.goal_index = len(self.goals) if self._on_approved and cmd.done \
                        else self.goal_index + 1
                    if self.goal_index >= len(self.goals):
                        self.status, self.phase = "completed", "done"
                        self.tracker.clear()
                        vx = wz = 0.0
                    elif not self._on_approved:
                        self._replan(PlanReason.NEXT_GOAL)
                        vx = wz = 0.0
                    # else: the approved path goes on through the next goal: keep driving
                else:
                    self._replan(PlanReason.LOCAL_MAP)  # a sub-goal / end of a partial path
                    vx = wz = 0.0
            elif p.map_kind == "local" and self._dist_since_plan >= p.replan_every_m:
                self._replan(PlanReason.LOCAL_MAP)
            elif self._off_path(pose):
                self._replan(PlanReason.OFF_PATH)
        if not lost and self.status is None and self.phase in ("stop", "backing"):
            vx, wz, mode = self._recover_step(pose, t)
        if self.status is not None:
            vx = wz = 0.0
        if self.phase == "cool":
            # Hold every joint at this tick's angle: a compliant hold, so a joint jammed at
            # its current limit yields and unloads. Holding the angles of the hold's start
            # instead kept a hip loaded and seed 7 (site 3) overheated again in the hold.
            q = np.asarray(frame.joint_positions_rad, dtype=float)
            self.rover.command(JointCommand(steer_angles_rad=q[:, 3].copy(),
                                            wheel_speeds_rad_s=np.zeros(4),
                                            limb_positions_rad=q[:, :3].copy()))
        else:
            self.rover.command(self.mobility.update(frame, vx, wz, mode, window, p.control_dt_s))
        self._last_cmd = (vx, wz, mode)
        if vx != 0.0 or wz != 0.0:
            self._last_motion_t = t
        c5 = time.perf_counter()
        tm["control"] += c5 - c3
        self.rover.step(p.control_dt_s)
        tm["rover"] += time.perf_counter() - c5 + (c1 - c0)  # sim step and sensor read
        phase = self.tracker.state.value if self.phase == "track" else self.phase
        if lost:
            phase = "localizing"
        return NavTick(t, frame, pose, health, phase, self.goal_index, wp, near, mode, vx, wz,
                       events, new_plan, plan_reason)

    def _handle_events(self, events: list[Any], pose: Pose, t: float) -> None:
        if not events:
            return
        rp = self.params.recovery
        for ev in events:
            kind = _kind(ev)
            if self.phase in ("stop", "backing") and kind in RECOVERABLE:
                continue  # expected while backing off the snag
            if kind in RECOVERABLE and t - self._last_motion_t > STALL_GRACE_S:
                continue  # a "stall" while commanded to stand still is no traverse failure
            if kind not in RECOVERABLE or not rp.enabled or self.recoveries >= rp.max_recoveries:
                why = "recovery off" if kind in RECOVERABLE and not rp.enabled else (
                    "recovery retries exhausted" if kind in RECOVERABLE else "not recoverable")
                self._fail(kind, f"{kind} at ({pose.x:.2f}, {pose.y:.2f}) m, t={t:.1f} s: {why}")
                return
            if self.phase in ("track", "plan"):
                self._pending_event = ev
                self._event_pose = pose
                self._event_cmd = (self._last_cmd[0], self._last_cmd[1])
                self._track_at_event = np.array(self._track_xy[:-1]).reshape(-1, 2)
                self._extra_backoffs = 0
                self.phase, self._recover_t0 = "stop", t
                self.tracker.clear()
                return

    def _thermal_step(self, frame: SensorFrame, t: float) -> None:
        """Enter or leave a thermal hold (phase "cool"; the rover stands with its limbs
        locked where they are). A hold while tracking or planning ends in a re-plan from
        where the rover stands; one while backing off goes on backing, its clocks moved on
        by the hold."""
        if self.phase == "done":
            return
        _, change = self.thermal.update(frame.winding_temps_c, t)
        if change == "start":
            self._cool_from, self.phase = self.phase, "cool"
            self.tracker.clear()
            self._reset_parts()
        elif change == "end":
            held = t - self.thermal.since_s
            if self._cool_from == "backing" and self._backaway is not None:
                self._backaway.shift_clock(held)
            elif self._cool_from == "stop":
                self._recover_t0 += held
            if self._cool_from in ("stop", "backing", "wait_map", "plan"):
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

    def _start_backaway(self, pose: Pose, t: float, distance_m: float) -> None:
        """Reverse along the executed track from pose: the part before the event that the
        rover has not backed along yet (trailing points nearer the event than R is)."""
        track = self._track_at_event
        at = self._event_pose or pose
        ref = np.array([at.x, at.y])
        reach = float(np.hypot(pose.x - at.x, pose.y - at.y))
        n = len(track)
        while n > 0 and float(np.linalg.norm(track[n - 1] - ref)) < reach:
            n -= 1
        self.phase = "backing"
        self._backaway = BackAway(track[:n], pose, t, self.params.recovery,
                                  self.spec.turn_rate_rad_s, distance_m)

    def _recover_step(self, pose: Pose, t: float) -> tuple[float, float, Mode]:
        rp = self.params.recovery
        if self.phase == "stop":
            if t - self._recover_t0 >= rp.stop_s:
                ev = self._pending_event
                at = self._event_pose or pose
                # The keep-out goes at the offending wheel; the back-off is long enough
                # for a turn on the spot clear of it.
                self._pending_keep_out = keep_out_at_wheel(
                    self.spec, rp, at, int(getattr(ev, "wheel", -1)), self._event_cmd[0],
                    self._event_cmd[1], at.z + rp.keep_out_height_m, _kind(ev), self.keep_outs)
                self._start_backaway(pose, t, backoff_for_turn_m(self.spec, rp, at,
                                                                 self._pending_keep_out))
            return 0.0, 0.0, Mode.ACTIVE
        assert self._backaway is not None
        vx, wz, st = self._backaway.update(pose, t)
        if st == "failed":
            # Wedged: mark the spot anyway and let the planner look for a way out from
            # here; the plan-failure budget then ends the trial if there is none.
            self.message = (f"back-off stalled after {self._backaway.displacement_m:.2f} m of "
                            f"{self._backaway.distance_m:.2f} m")
        if st in ("done", "failed"):
            if self._pending_keep_out is not None:
                self.keep_outs.append(self._pending_keep_out)  # full size; see _plan
                self._pending_keep_out = None
            self._reset_parts()
            self._replan(PlanReason.RECOVERY)
        return vx, wz, Mode.ACTIVE

    def stop_rover(self, settle_s: float = 1.0) -> None:
        """Command a zero twist and step for settle_s so the rover comes to rest."""
        for _ in range(max(1, int(round(settle_s / self.params.control_dt_s)))):
            frame = self.rover.read()
            self.localizer.update(frame)
            self.rover.command(self.mobility.update(frame, 0.0, 0.0, Mode.ACTIVE, None,
                                                    self.params.control_dt_s))
            self.rover.step(self.params.control_dt_s)

    def cancel(self) -> None:
        """End the mission now (the caller then calls stop_rover)."""
        if self.status is None:
            self.status, self.phase, self.message = "cancelled", "done", "cancelled"
            self.tracker.clear()
