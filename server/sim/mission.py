"""Run one mission in the simulator: site, map, rover, localizer, navigator, metrics, log.

``run_mission(config)`` generates the site, loads (or builds and caches) its global map,
puts a SimRover at the site's start, and runs the engine's Navigator with a Localizer
(SLAM or truth), the Planner (in process), the MobilityController and the FailureMonitor
until the last goal, a disengagement, a cancel or the sim-time limit. Truth is used only
to score the run. The types live in ``server.sim.mission_types`` and are re-exported.
Same config (seed) -> same run: the planner's budget is counted in motion checks
(``MissionConfig.plan_budget``), not in seconds, so a loaded machine plans the same paths.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from server.autonomy.navigator import Navigator, NavigatorParams, NavTick
from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut, RecoveryParams, apply_keep_outs
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.transforms import Pose
from server.sim.mission_record import MissionRecord
from server.sim.mission_types import (
    METRIC_KEYS,
    MOTIONS_PER_PLAN_S,
    PLAN_TIME_CAP_FACTOR,
    MissionConfig,
    MissionControl,
    MissionResult,
    MissionStatus,
    Telemetry,
)
from server.sim.run_log import RunLog

__all__ = [
    "METRIC_KEYS",
    "MissionConfig",
    "MissionControl",
    "MissionResult",
    "MissionStatus",
    "Telemetry",
    "make_plan_fn",
    "run_mission",
]

TELEMETRY_PERIOD_S = 0.5
"""Sim-time period of telemetry callbacks and MCAP telemetry/pose messages (s)."""
LOCAL_PLAN_TIME_S = 1.5
"""Planner budget per sub-goal on a local-only map (s); ABIT* finds 15-25 m global-map
paths in a median 0.1 s, and local sub-goals lie within 6 m."""
SCAN_LOG_PERIOD_S = 1.0
"""Sim-time period of the (downsampled) LiDAR scans written to the MCAP log (s)."""


def make_plan_fn(spec: RoverSpec, cfg: MissionConfig) -> Callable[..., PlannedPath]:
    """The Navigator's plan function: the OMPL Planner on the map plus keep-out pillars.

    A Planner (its settle lookup) is reused while the map object and keep-outs are the same.
    When the rover's own pose does not settle on the map (e.g. a wheel over a patch the
    survey missed, or a local map whose blind disk the stance ground did not cover), the
    plan starts from the nearest settleable pose within 1 m (3 m on a local-only map)
    instead (the tracker drives there first); a goal that does not settle still fails.
    """
    from server.autonomy.errors import GoalNotTraversable
    from server.autonomy.planner import Planner
    from server.autonomy.planner.endpoints import nearest_settleable
    from server.autonomy.planner.sampler import StateValidity

    cache: dict[str, Any] = {"key": None, "planner": None, "n": 0}

    def plan(tmap: Any, start: tuple[float, float, float], goal: tuple[float, float],
             keep_outs: Sequence[KeepOut]) -> PlannedPath:
        key = (id(tmap), tuple(keep_outs))
        if cache["key"] != key:
            cache["planner"] = Planner(apply_keep_outs(tmap, keep_outs), spec)
            cache["key"] = key
        cache["n"] += 1
        planner = cache["planner"]

        # A local-only sub-goal lies within a few metres and may be unreachable on the
        # partial map; allow_partial then spends the whole budget (no exact solution ends
        # it early), for each of up to four candidates, at every replan. Cap it.
        budget_s = cfg.plan_time_s if cfg.map_kind == "global" else \
            min(cfg.plan_time_s, LOCAL_PLAN_TIME_S)
        # A budget in motion checks: the same seed plans the same paths on a loaded machine
        # (a first plan past a 5 s wall-clock budget used to go to the lattice fallback).
        by_motions = cfg.plan_budget == "motions"
        max_motions = max(1, round(budget_s * MOTIONS_PER_PLAN_S)) if by_motions else None
        time_s = budget_s * PLAN_TIME_CAP_FACTOR if by_motions else budget_s

        def run(s: tuple[float, float, float]) -> PlannedPath:
            return planner.plan(
                s, [goal], planner=cfg.planner, time_s=time_s, modes=cfg.modes,
                single_mode=cfg.single_mode,
                stop_at_first=cfg.plan_stop_at_first, seed=cfg.seed * 1000 + cache["n"],
                allow_partial=cfg.map_kind == "local", lattice_fallback=cfg.map_kind == "global",
                max_motions=max_motions)

        near_key = (key, tuple(start))
        if cache.get("near_key") == near_key:  # same start on the same map: known to fail
            near = cache["near"]
            if near is None:
                raise cache["start_error"]
            return run(near)
        try:
            return run(start)
        except GoalNotTraversable as exc:
            if not str(exc).startswith("start"):
                raise
            # Local-only maps are sparse near the rover, so search farther than on the survey
            # map. The navigator tries several sub-goals from one start: search once per start.
            radius = 3.0 if cfg.map_kind == "local" else 1.0
            near = nearest_settleable(StateValidity(planner.settler, cfg.modes,
                                                    single_mode=cfg.single_mode), start[0],
                                      start[1], search_radius_m=radius)
            cache.update(near_key=near_key, near=near, start_error=exc)
            if near is None:
                raise
            return run(near)

    return plan


def _event_dict(ev: Any) -> dict[str, Any]:
    kind = getattr(ev, "kind", "")
    return {"kind": str(getattr(kind, "value", kind)), "t_s": float(getattr(ev, "t_s", 0.0)),
            "x": float(getattr(ev, "x", math.nan)), "y": float(getattr(ev, "y", math.nan)),
            "wheel": int(getattr(ev, "wheel", -1)),
            "detail": getattr(ev, "detail", {}) if isinstance(getattr(ev, "detail", {}),
                                                              dict) else str(ev.detail)}


def _telemetry(tick: NavTick, truth_pose: Pose, speed: float, rec: MissionRecord,
               nav: Navigator, energy_j: float, z4_exe: float, z4_plan: float | None,
               new_plan: PlannedPath | None) -> Telemetry:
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
        new_plan=new_plan)


def run_mission(config: MissionConfig, control: MissionControl | None = None,
                on_telemetry: Callable[[Telemetry], None] | None = None,
                spec: RoverSpec = DEFAULT_SPEC) -> MissionResult:
    """Run one mission to its end (see module docstring); never leaves the rover moving."""
    from server.autonomy.energy import EnergyMeter
    from server.autonomy.failure_monitor import FailureMonitor
    from server.autonomy.mobility import MobilityController
    from server.sim.sim_rover import SimRover
    from server.sim.sites import generate_site

    config.validate()
    wall0 = time.perf_counter()
    control = control or MissionControl()
    site = generate_site(config.site_id, config.seed, config.size_m)
    if site.mission is None and config.goals is None:
        from server.autonomy.errors import InvalidInput
        raise InvalidInput(f"site {config.site_id} has no suggested mission: pass goals")
    goals = list(config.goals) if config.goals is not None else \
        [tuple(g) for g in site.mission.goals]  # type: ignore[union-attr]
    start = site.mission.start if site.mission is not None else \
        (config.size_m / 2, config.size_m / 2, 0.0)
    global_map = None
    if config.map_kind == "global" or config.localizer == "slam":
        from server.sim.site_map import load_or_build_site_map
        global_map = load_or_build_site_map(config.site_id, config.seed, config.size_m)
    need_lidar = config.localizer == "slam" or config.map_kind == "local" or \
        config.out_dir is not None
    rover = SimRover(site, spec, start=start, seed=config.seed, lidar=need_lidar)
    log: RunLog | None = None
    try:
        truth0 = rover.truth().world_from_rover
        localizer: Any
        if config.localizer == "truth":
            from server.autonomy.localization import TruthLocalizer
            localizer = TruthLocalizer(rover.truth)
        else:
            from server.autonomy.localization import SlamLocalizer
            localizer = SlamLocalizer(spec, global_map if config.map_kind == "global" else None,
                                      truth0, seed=config.seed)
        params = NavigatorParams(map_kind=config.map_kind,
                                 recovery=RecoveryParams(enabled=config.recovery))
        nav = Navigator(spec, rover, localizer, make_plan_fn(spec, config),
                        MobilityController(spec), goals,
                        global_map=global_map if config.map_kind == "global" else None,
                        failure_monitor=FailureMonitor(spec), params=params)
        energy = EnergyMeter(spec)
        rec = MissionRecord()
        if config.out_dir is not None:
            log = RunLog(config.out_dir / "run.mcap", seed=config.seed)
        loop0, cpu0, main0 = time.perf_counter(), time.process_time(), time.thread_time()
        status = _loop(config, control, on_telemetry, rover, nav, energy, rec, log)
        loop_wall_s = time.perf_counter() - loop0
        loop_cpu_s = time.process_time() - cpu0
        loop_main_cpu_s = time.thread_time() - main0
        nav.stop_rover()
        # Simulator truth, for scoring only: which fragile patches really broke.
        truth_collapses = [{"t_s": float(c.t_s), "patch": int(c.patch_index), "x": float(c.x),
                            "y": float(c.y), "load_n": float(c.load_n)} for c in rover.collapses]
    finally:
        if log is not None:
            log.close()
        rover.close()
    completed = status == "completed"
    m: dict[str, Any] = dict(rec.metrics(spec, nav.plans, energy.total_j, nav.failures,
                                         nav.recoveries, len(nav.events), nav.plan_wall_s,
                                         completed).to_dict())
    m.update({"wall_s": time.perf_counter() - wall0, "sim_s": rec.t_s[-1] if rec.t_s else 0.0,
              "goals_reached": nav.goal_index, "n_plans": len(nav.plans),
              "keep_outs": [k.to_dict() for k in nav.keep_outs],
              "loop_wall_s": loop_wall_s, "timings_s": dict(nav.timings_s),
              "truth_collapses": truth_collapses})
    loop_sim_s = rec.t_s[-1] - rec.t_s[0] if len(rec.t_s) > 1 else 0.0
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
        status=status, metrics=m, events=[_event_dict(e) for e in nav.events],
        failure_class=nav.failure_class if status == "failed" else None, plans=nav.plans,
        track=rec.track, config=config, message=nav.message if status != "completed" else "",
        log_path=None if log is None else log.path)
    result.trace = rec.trace()
    result.trace["goals"] = np.asarray(goals, dtype=float).reshape(-1, 2)
    if config.out_dir is not None:
        config.out_dir.mkdir(parents=True, exist_ok=True)
        (config.out_dir / "summary.json").write_text(
            json.dumps(result.to_dict(), indent=2, default=str))
    return result


def _loop(config: MissionConfig, control: MissionControl,
          on_telemetry: Callable[[Telemetry], None] | None, rover: Any, nav: Navigator,
          energy: Any, rec: MissionRecord, log: RunLog | None) -> str:
    dt = nav.params.control_dt_s
    next_tele = next_scan = 0.0
    plan_since_tele: PlannedPath | None = None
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
        truth = rover.truth()
        energy.add(tick.frame, dt)
        z4 = rec.add(truth, tick.estimate, tick.phase, nav.plans, tick.nearest_index)
        pose = truth.world_from_rover
        speed = 0.0 if last_xyz is None else float(np.linalg.norm(pose.position - last_xyz)) / dt
        last_xyz = pose.position
        if tick.new_plan is not None:
            plan_since_tele = tick.new_plan
            if log is not None:
                log.plan(tick.t_s, tick.new_plan)
        if log is not None:
            for ev in tick.events:
                log.event(tick.t_s, _event_dict(ev))
            if tick.frame.lidar is not None and tick.t_s + 1e-9 >= next_scan:
                next_scan = tick.t_s + SCAN_LOG_PERIOD_S
                pts = np.asarray(tick.frame.lidar.points_sensor, dtype=float)
                m = pose.matrix()
                mount = np.asarray(nav.spec.lidar.mount_in_rover_m)
                log.lidar(tick.t_s, (pts + mount) @ m[:3, :3].T + m[:3, 3])
        if tick.t_s + 1e-9 >= next_tele or nav.status is not None:
            next_tele = tick.t_s + TELEMETRY_PERIOD_S
            tele = _telemetry(tick, pose, speed, rec, nav, energy.total_j,
                              float(truth.contacts_world[3, 2]), z4, plan_since_tele)
            plan_since_tele = None
            if log is not None:
                log.pose(tick.t_s, pose, tick.estimate)
                log.telemetry(tick.t_s, tele.to_dict())
            if on_telemetry is not None:
                on_telemetry(tele)
        if tick.t_s >= config.max_sim_s and nav.status is None:
            nav._fail("timeout", f"mission exceeded max_sim_s = {config.max_sim_s} s")
    return nav.status or "cancelled"
