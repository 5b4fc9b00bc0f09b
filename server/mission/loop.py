"""The mission loop: world, localizer, navigator, metrics and log of one mission.

``run_mission(config, open_world)`` asks the world factory for the rover, its start and
the prior map (the simulator's is ``server.sim.mission_world.open_sim_world``), and runs
the engine's Navigator with a Localizer (SLAM or truth), the plan function
(:func:`server.mission.plan_fn.make_plan_fn`), the MobilityController and the
FailureMonitor until the last goal, a disengagement, a cancel or the sim-time limit. Truth
is used only to score the run. Same config (seed) -> same run: the planner's budget is
counted in motion checks (``MissionConfig.plan_budget``), not in seconds, so a loaded
machine plans the same paths.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from server.autonomy.energy import EnergyMeter
from server.autonomy.errors import InvalidInput
from server.autonomy.failure_monitor import FailureMonitor
from server.autonomy.localization.truth import TruthLocalizer
from server.autonomy.mobility import MobilityController
from server.autonomy.navigator import Navigator, NavigatorParams, NavTick
from server.autonomy.path import PlannedPath
from server.autonomy.recovery import RecoveryParams
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.transforms import Pose
from server.mission.config import MissionConfig
from server.mission.control import MissionControl
from server.mission.failure_truth import observed_kind
from server.mission.heap import release_freed_memory
from server.mission.intervention import Operator, OperatorReset
from server.mission.messages import (
    FailureReport,
    MissionResult,
    NewPlan,
    PlanEvent,
    Telemetry,
)
from server.mission.plan_fn import make_plan_fn
from server.mission.record import MissionRecord, truth_verdict
from server.mission.run_log import RunLog
from server.mission.world import MissionWorld, WorldFactory, WorldRequest

TELEMETRY_PERIOD_S = 0.5
"""Sim-time period of telemetry callbacks and MCAP telemetry/pose messages (s)."""
SCAN_LOG_PERIOD_S = 1.0
"""Sim-time period of the (downsampled) LiDAR scans written to the MCAP log (s)."""
HEAP_TRIM_PERIOD_S = 30.0
"""Sim-time period of returning freed heap memory (SLAM's per-sweep arrays) to the system
(s); also after every plan. A trim with little to return costs ~0.1 ms."""


def _event_key(ev: Any) -> tuple[str, float, int]:
    kind = getattr(ev, "kind", "")
    return (str(getattr(kind, "value", kind)), float(getattr(ev, "t_s", 0.0)),
            int(getattr(ev, "wheel", -1)))


def _telemetry(tick: NavTick, truth_pose: Pose, speed: float, rec: MissionRecord,
               nav: Navigator, energy_j: float, z4_exe: float, z4_plan: float | None) -> Telemetry:
    d = rec.distance_m()
    cur = np.abs(np.asarray(tick.frame.motor_currents_a, dtype=float))
    return Telemetry(
        t_s=tick.t_s, world_from_rover=truth_pose, estimate=tick.estimate,
        tracker_state=tick.phase, waypoint_index=tick.waypoint_index,
        goal_index=tick.goal_index, mode=tick.mode.value, speed_mps=speed, distance_m=d,
        energy_kj_per_m=energy_j / 1000.0 / d if d > 0 else 0.0, failures=nav.failures,
        recoveries=nav.recoveries, localization_health=tick.health,
        wheel4_contact_z_m=z4_exe, wheel4_planned_z_m=z4_plan,
        motor_current_max_a=float(cur.max()), motor_current_mean_a=float(cur.mean()),
        keep_outs=list(nav.keep_outs))


def run_mission(config: MissionConfig, open_world: WorldFactory,
                control: MissionControl | None = None,
                on_telemetry: Callable[[Telemetry], None] | None = None,
                spec: RoverSpec = DEFAULT_SPEC,
                approved_plan: PlannedPath | None = None,
                on_plan: Callable[[NewPlan], None] | None = None) -> MissionResult:
    """Run one mission to its end (see module docstring); never leaves the rover moving.

    Args:
        config: The mission (validated here; InvalidInput names a bad field).
        open_world: Opens the rover's world (the simulator's ``open_sim_world``).
        control: Cancel / pause / resume handle polled every tick (None: a private one).
        on_telemetry: Called with each Telemetry (~2 Hz of sim time), on the loop's thread.
        on_plan: Called with each NewPlan as it is made, on the loop's thread.
        spec: The rover's numbers.
        approved_plan: The operator's approved path through every goal (``config.plan_id``'s
            path): tracked from the first tick, re-planned only when left behind.
    """
    config.validate()
    wall0 = time.perf_counter()
    control = control or MissionControl()
    world = open_world(WorldRequest(
        site_id=config.site_id, seed=config.seed, size_m=config.size_m,
        lidar=config.localizer == "slam" or config.map_kind == "local" or
        config.out_dir is not None,
        global_map=config.map_kind == "global" or config.localizer == "slam"), spec)
    log: RunLog | None = None
    # The site generator's and the map load's temporaries are freed but held by the heap.
    release_freed_memory()
    try:
        goals = _goals(config, world)
        global_map = world.global_map
        truth0 = world.truth().world_from_rover
        localizer: Any
        make_slam: Callable[[Pose], Any] | None = None
        if config.localizer == "truth":
            localizer = TruthLocalizer(world.truth)
        else:
            # SLAM loads small_gicp and open3d: only a SLAM mission pays for them.
            from server.autonomy.localization.slam import SlamLocalizer

            def make_slam(pose: Pose) -> Any:
                return SlamLocalizer(spec, global_map if config.map_kind == "global" else None,
                                     pose, seed=config.seed)

            localizer = make_slam(truth0)
        operator = None
        if config.operator_interventions:
            if not isinstance(world, OperatorReset):
                raise InvalidInput("operator_interventions needs a world an operator can reset "
                                   "(the simulator's); this world has no operator_reset")
            operator = Operator(world, make_slam, config.max_sim_s)
        params = NavigatorParams(map_kind=config.map_kind,
                                 recovery=RecoveryParams(enabled=config.recovery))
        nav = Navigator(spec, world.rover, localizer, make_plan_fn(spec, config),
                        MobilityController(spec), goals,
                        global_map=global_map if config.map_kind == "global" else None,
                        failure_monitor=FailureMonitor(spec), params=params,
                        approved_plan=approved_plan)
        energy = EnergyMeter(spec)
        rec = MissionRecord()
        if config.out_dir is not None:
            log = RunLog(config.out_dir / "run.mcap", seed=config.seed)
        loop0, cpu0, main0 = time.perf_counter(), time.process_time(), time.thread_time()
        plan_events: list[PlanEvent] = []
        truth_kinds: dict[tuple[str, float, int], str] = {}
        status = _loop(config, control, on_telemetry, on_plan, world, nav, energy, rec, log,
                       plan_events, operator, truth_kinds)
        loop_wall_s = time.perf_counter() - loop0
        loop_cpu_s = time.process_time() - cpu0
        loop_main_cpu_s = time.thread_time() - main0
        nav.stop_rover()
        # World truth, for scoring only: which fragile patches really broke.
        truth_summary = world.truth_summary()
    finally:
        if log is not None:
            log.close()
        world.close()
    # Completion is judged on the truth: a navigator that believes it arrived on its
    # estimate, while the true pose ended outside the goal tolerance, did not complete.
    arrival = rec.goal_check(goals, nav.params.goal_tolerance_m, nav.goal_index)
    status, failures, failure_class, message = truth_verdict(
        status, arrival, len(goals), nav.failures, nav.failure_class, nav.message)
    completed = status == "completed"
    m: dict[str, Any] = dict(rec.metrics(spec, nav.plans, energy.total_j, failures,
                                         nav.recoveries, len(nav.events), nav.plan_wall_s,
                                         completed).to_dict())
    m["rmse_wheel_contact_tracking_m"] = m["rmse_wheel_contact_m"]
    m["rmse_wheel_contact_traverse_m"] = rec.contact_rmse(nav.plans, traverse=True)
    m.update(arrival)
    if operator is not None:
        m.update(operator.summary())
    m.update({"wall_s": time.perf_counter() - wall0, "sim_s": float(rec.t_s[-1]) if len(rec) else 0.0,
              "goals_reached": nav.goal_index, "n_plans": len(nav.plans),
              "keep_outs": [k.to_dict() for k in nav.keep_outs],
              "loop_wall_s": loop_wall_s, "timings_s": dict(nav.timings_s),
              **truth_summary})
    m["energy_breakdown"] = energy.breakdown.to_dict()
    m["failure_class_truth"] = _truth_class(failure_class, nav.events, truth_kinds)
    m["replans"] = sum(1 for e in plan_events if e.replan)
    loop_sim_s = float(rec.t_s[-1] - rec.t_s[0]) if len(rec) > 1 else 0.0
    m["loop_sim_s"] = loop_sim_s
    m["realtime_factor"] = loop_sim_s / loop_wall_s if loop_wall_s > 0 else None
    # CPU-time based factor: robust to other jobs sharing the cores (threads add up).
    m["loop_cpu_s"] = loop_cpu_s
    m["realtime_factor_cpu"] = loop_sim_s / loop_cpu_s if loop_cpu_s > 0 else None
    # The loop's own thread only (the LiDAR worker casts beside it): an upper bound of the
    # loop's speed on an unshared 2-core machine (waits for the worker are not counted).
    m["loop_main_cpu_s"] = loop_main_cpu_s
    m["realtime_factor_main_cpu"] = loop_sim_s / loop_main_cpu_s if loop_main_cpu_s > 0 else None
    result = MissionResult(
        status=status, metrics=m,
        events=[FailureReport.of(e, truth_kinds.get(_event_key(e))) for e in nav.events],
        failure_class=failure_class if status == "failed" else None, plans=nav.plans,
        plan_events=plan_events,
        track=rec.track, config=config, message=message if status != "completed" else "",
        log_path=None if log is None else log.path)
    result.trace = rec.trace()
    result.trace["goals"] = np.asarray(goals, dtype=float).reshape(-1, 2)
    if config.out_dir is not None:
        config.out_dir.mkdir(parents=True, exist_ok=True)
        (config.out_dir / "summary.json").write_text(
            json.dumps(result.to_dict(), indent=2, default=str))
    return result


def _truth_class(failure_class: str | None, events: list[Any],
                 truth_kinds: dict[tuple[str, float, int], str]) -> str | None:
    """The ending failure's kind as an observer gives it (``server.mission.failure_truth``):
    that of the latest event of the monitor's ending kind, if the world told; else as is."""
    for ev in reversed(events):
        key = _event_key(ev)
        if key[0] == failure_class and key in truth_kinds:
            return truth_kinds[key]
    return failure_class


def _goals(config: MissionConfig, world: MissionWorld) -> list[tuple[float, float]]:
    """The config's goals, or else the world's suggested ones (InvalidInput if neither)."""
    if config.goals is not None:
        return list(config.goals)
    if world.suggested_goals is None:
        raise InvalidInput(f"site {config.site_id} has no suggested mission: pass goals")
    return list(world.suggested_goals)


def _loop(config: MissionConfig, control: MissionControl,
          on_telemetry: Callable[[Telemetry], None] | None,
          on_plan: Callable[[NewPlan], None] | None, world: MissionWorld, nav: Navigator,
          energy: Any, rec: MissionRecord, log: RunLog | None,
          plan_events: list[PlanEvent], operator: Operator | None = None,
          truth_kinds: dict[tuple[str, float, int], str] | None = None) -> str:
    dt = nav.params.control_dt_s
    next_tele = next_scan = 0.0
    next_trim = HEAP_TRIM_PERIOD_S
    last_xyz: np.ndarray | None = None
    while nav.status is None:
        if control.cancelled:
            nav.cancel()
            break
        if control.paused:
            nav.stop_rover()
            while control.paused and not control.cancelled:
                control.wait_while_paused(0.1)
            continue
        tick = nav.step()
        truth = world.truth()
        if truth_kinds is not None:
            for ev in tick.events:  # what an observer sees the wheel caught on, now
                key = _event_key(ev)
                observed = observed_kind(key[0], world)
                if observed is not None:
                    truth_kinds[key] = observed
        energy.add(tick.frame, dt, tick.phase)
        z4 = rec.add(truth, tick.estimate, tick.phase, nav.plans, tick.nearest_index,
                     energy_j=energy.total_j, mode=tick.mode)
        pose = truth.world_from_rover
        speed = 0.0 if last_xyz is None else float(np.linalg.norm(pose.position - last_xyz)) / dt
        last_xyz = pose.position
        if tick.new_plan is not None or tick.t_s >= next_trim:
            release_freed_memory()  # e.g. the plan's settle and motion arrays, freed but held
            next_trim = tick.t_s + HEAP_TRIM_PERIOD_S
        if tick.new_plan is not None:
            event = PlanEvent.of(tick.t_s, tick.plan_reason, tick.goal_index,
                                 tick.estimate.x, tick.estimate.y)
            plan_events.append(event)
            if on_plan is not None:
                on_plan(NewPlan(event=event, path=tick.new_plan))
            if log is not None:
                log.plan(tick.t_s, tick.new_plan)
                log.event(tick.t_s, event.to_dict())
        if log is not None:
            for ev in tick.events:
                log.event(tick.t_s, FailureReport.of(ev).to_dict())
            if tick.frame.lidar is not None and tick.t_s + 1e-9 >= next_scan:
                next_scan = tick.t_s + SCAN_LOG_PERIOD_S
                pts = np.asarray(tick.frame.lidar.points_sensor, dtype=float)
                m = pose.matrix()
                mount = np.asarray(nav.spec.lidar.mount_in_rover_m)
                log.lidar(tick.t_s, (pts + mount) @ m[:3, :3].T + m[:3, 3])
        if tick.t_s + 1e-9 >= next_tele or nav.status is not None:
            next_tele = tick.t_s + TELEMETRY_PERIOD_S
            tele = _telemetry(tick, pose, speed, rec, nav, energy.total_j,
                              float(truth.contacts_world[3, 2]), z4)
            if log is not None:
                log.pose(tick.t_s, pose, tick.estimate)
                log.telemetry(tick.t_s, tele.to_dict())
            if on_telemetry is not None:
                on_telemetry(tele)
        if operator is not None and operator.maybe_intervene(nav, rec, pose, tick.t_s):
            last_xyz = None
            continue
        elapsed = tick.t_s + (0.0 if operator is None else operator.time_s)
        if elapsed >= config.max_sim_s and nav.status is None:
            nav.fail("timeout", f"mission exceeded max_sim_s = {config.max_sim_s} s")
    return nav.status or "cancelled"
