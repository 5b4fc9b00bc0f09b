"""MissionManager: the one simulated rover of a server, its mission queue and shared state.

Every client (REST, websocket, the viser console, other browsers) goes through one manager,
so all of them see the same goal list, current plan, running mission and telemetry. Missions
run one at a time, each in its own process (:class:`MissionRun`); planning runs in a worker
process (:class:`PlanWorker`). Readers take :meth:`MissionManager.snapshot`.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from typing import Any

from server.api.errors import Conflict, NotFound
from server.api.goal_list import Goal, GoalList
from server.api.mission_state import MissionOptionsSpec, QueuedMission, Snapshot, TerrainView
from server.api.mission_worker import Killed, MissionRun, MissionTarget, mission_child
from server.api.plan_worker import PlanJob, PlanWorker
from server.api.recorder import Recorder
from server.api.settings import Settings
from server.api.site_maps import SiteMaps
from server.api.store import Store, wire
from server.autonomy.errors import InvalidInput
from server.autonomy.navigator_types import PlanReason
from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut
from server.mission.config import MissionConfig
from server.mission.messages import LiveMessage, NewPlan, PlanEvent, PlanProgress, Telemetry
from server.mission.plan_options import PlanOptions

log = logging.getLogger(__name__)
TRACK_KEEP = 5000  # live track points kept in memory for the console


START_TOLERANCE_M = 0.05
"""An approved plan must start this close (xy) to where the mission's rover starts (m)."""


class MissionManager:
    """Owns the rover: mission queue, goal list, current plan, latest telemetry.

    Args:
        settings: Server settings (limits, default site, seed).
        store: Persistence of missions, plans, metrics and events.
        site_maps: The sites and their maps (for validation and planning).
        mission_target: The mission process body (``mission_child``; tests pass their own).
    """

    def __init__(self, settings: Settings, store: Store, site_maps: SiteMaps,
                 mission_target: MissionTarget = mission_child) -> None:
        self.settings = settings
        self._mission_target = mission_target
        self.store = store
        self.site_maps = site_maps
        self.goals = GoalList(settings.max_goals)
        self._planner = PlanWorker()
        self.recorder = Recorder(store, settings.record_flush_s)
        self._lock = threading.RLock()
        self._queue: deque[QueuedMission] = deque()
        self._running: tuple[int, MissionRun] | None = None
        self._cancel_requested: set[int] = set()
        self._plan: PlannedPath | None = None
        self._plan_version = 0
        self._plan_id: int | None = None
        self._plan_events: list[PlanEvent] = []
        self._telemetry: Telemetry | None = None
        self._telemetry_seq = 0
        self._track: deque[tuple[float, float, float]] = deque(maxlen=TRACK_KEEP)
        self._last_mission_id: int | None = None
        self._closed = False
        self._progress: list[PlanProgress] = []  # best-cost improvements of the latest plan
        self._progress_version = 0
        self._planning = False
        self.console_url: str | None = None  # set by ``rover serve`` once the console is up

    # ---- readers --------------------------------------------------------------------------
    def snapshot(self, with_track: bool = True) -> Snapshot:
        """A consistent copy; ``with_track=False`` skips copying the track (fast readers)."""
        goals, goals_version = self.goals.snapshot()
        with self._lock:
            return Snapshot(
                goals=goals, goals_version=goals_version, plan=self._plan,
                plan_version=self._plan_version,
                running_id=None if self._running is None else self._running[0],
                queued_ids=[q.mission_id for q in self._queue], telemetry=self._telemetry,
                telemetry_seq=self._telemetry_seq,
                track=list(self._track) if with_track else [],
                last_mission_id=self._last_mission_id, plan_id=self._plan_id,
                plan_events=list(self._plan_events),
            )

    def mission(self, mission_id: int) -> dict[str, Any]:
        """The stored mission plus live telemetry while it runs. Raises NotFound."""
        row = self.store.get_mission(mission_id)
        if row is None:
            raise NotFound(f"no mission {mission_id}; GET /api/v1/missions lists them")
        with self._lock:
            if self._last_mission_id == mission_id and self._telemetry is not None:
                row["telemetry"] = wire(self._telemetry)
        return row

    # ---- validation -----------------------------------------------------------------------
    def _check_site(self, site_id: int | None) -> int:
        site_id = self.settings.site if site_id is None else site_id
        self.site_maps.check_site_id(site_id)
        return site_id

    def _check_goals(self, site_id: int, goals: list[Goal], modes: int,
                     single_mode: str = MissionConfig.single_mode,
                     start: tuple[float, float, float] | None = None,
                     keep_outs: tuple[KeepOut, ...] = ()) -> None:
        if len(goals) > self.settings.max_goals:
            raise InvalidInput(f"{len(goals)} goals given; at most {self.settings.max_goals} "
                               "are allowed (ROVER_MAX_GOALS)")
        self.site_maps.check_goals(site_id, goals, modes=modes, single_mode=single_mode,
                                   start=start, keep_outs=keep_outs)

    def _check_plan_time(self, plan_time_s: float) -> None:
        lo, hi = self.settings.plan_time_min_s, self.settings.plan_time_max_s
        if not lo <= plan_time_s <= hi:
            raise InvalidInput(f"plan_time_s {plan_time_s} s is outside the allowed range "
                               f"[{lo}, {hi}] s; pick a value within it")

    def terrain_view(self) -> TerrainView:
        """The server's map for display and goal picking (the console's terrain): the served
        map's surface (built in the site worker first if needed), where goals are checked."""
        site_id = self.settings.site
        info = self.site_maps.site_info(site_id)
        c = info.size_m / 2.0
        start = info.start if info.start is not None else (c, c, 0.0)
        mesh = self.site_maps.terrain(site_id)
        return TerrainView(mesh.vertices, mesh.triangles, info.size_m, start)

    # ---- the goal list (REST's /goals and the console's clicks and edits) ------------------
    def add_goal(self, x: float, y: float, yaw_rad: float | None = None) -> int:
        """Append a goal once it is checked: on the map, and the rover settles there.

        Returns the list's new version. Raises InvalidInput (bad number, list full),
        OutsideMap or GoalNotTraversable (the reason and the nearest settleable pose).
        """
        goal = Goal(x, y, yaw_rad)
        self.site_maps.check_goals(self.settings.site, [goal])
        return self.goals.add(goal)

    def replace_goals(self, goals: list[Goal]) -> int:
        """Replace the whole list, each goal checked as in :meth:`add_goal`."""
        if len(goals) > self.settings.max_goals:
            raise InvalidInput(f"{len(goals)} goals given; at most {self.settings.max_goals} "
                               "are allowed (ROVER_MAX_GOALS)")
        self.site_maps.check_goals(self.settings.site, goals)
        return self.goals.replace(goals)

    def remove_goal(self, index: int) -> int:
        return self.goals.remove(index)

    def reorder_goals(self, order: list[int]) -> int:
        return self.goals.reorder(order)

    def clear_goals(self) -> int:
        return self.goals.clear()

    # ---- planning -------------------------------------------------------------------------
    def plan(
        self,
        goals: list[Goal],
        site_id: int | None = None,
        start: tuple[float, float, float] | None = None,
        options: PlanOptions | None = None,
        seed: int = 0,
        keep_outs: tuple[KeepOut, ...] = (),
    ) -> tuple[int, PlannedPath]:
        """Plan start -> goals around ``keep_outs`` in the worker (blocking: call off the event loop).

        Returns:
            (stored plan id, the path); the path becomes the current plan.
        Raises:
            InvalidInput / OutsideMap / GoalNotTraversable: bad request (422).
            Unavailable: the map is still building or the worker died (503).
        """
        options = options or PlanOptions()
        options.validate()
        site_id = self._check_site(site_id)
        if not goals:
            raise InvalidInput("no goals to plan to: add at least one goal")
        self._check_plan_time(options.plan_time_s)
        if start is None:
            start = self.site_maps.suggested_start(site_id)
        self.site_maps.check_goals(site_id, [Goal(*start)], what="start", modes=options.modes,
                                   single_mode=options.single_mode, keep_outs=keep_outs)
        # After the start: a refused goal's message names the nearest point reachable from it.
        self._check_goals(site_id, goals, options.modes, options.single_mode, start, keep_outs)
        job = PlanJob(
            site_id=site_id, seed=self.settings.seed, size_m=self.settings.site_size_m,
            start=start, goals=tuple(g.as_tuple() for g in goals), options=options,
            plan_seed=seed, keep_outs=keep_outs,
        )
        with self._lock:
            self._progress, self._planning = [], True
            self._progress_version += 1
        try:
            path = self._planner.plan(job, self._on_plan_progress)
        finally:
            with self._lock:
                self._planning = False
                self._progress_version += 1
        request = {"site_id": site_id, "map_seed": self.settings.seed,
                   "size_m": self.settings.site_size_m, "start": list(start),
                   "goals": [list(g.as_tuple()) for g in goals], **options.to_dict(),
                   "seed": seed, **({"keep_outs": [k.to_dict() for k in keep_outs]} if keep_outs else {})}
        plan_id = self.store.save_plan(request, wire(path))
        with self._lock:
            self._plan = path
            self._plan_version += 1
            self._plan_id = plan_id
        return plan_id, path

    def _on_plan_progress(self, point: PlanProgress) -> None:
        with self._lock:
            self._progress.append(point)
            self._progress_version += 1

    def plan_progress(self) -> tuple[int, bool, list[PlanProgress]]:
        """(version, planning now, the best-cost improvements of the latest plan)."""
        with self._lock:
            return self._progress_version, self._planning, list(self._progress)

    def plan_goal_list(self, options: PlanOptions | None = None) -> tuple[int, PlannedPath]:
        """Plan through the shared goal list (the console's Plan button)."""
        goals, _ = self.goals.snapshot()
        return self.plan(goals, options=options, seed=self.settings.seed)

    def approved_plan(self, plan_id: int, site_id: int, seed: int,
                      goals: list[Goal] | None,
                      options: PlanOptions) -> tuple[list[Goal], PlannedPath]:
        """The stored plan ``plan_id``, checked to be the one this mission would drive.

        Returns:
            (the plan's goals, its path).
        Raises:
            NotFound: no such plan (404).
            Conflict: "plan again": the goals, site, map or plan options differ from the
                plan's, it starts away from the rover, or it does not reach every goal (409).
        """
        row = self.store.get_plan(plan_id)
        if row is None:
            raise NotFound(f"no plan {plan_id}: POST /api/v1/plans (or the console's Plan) "
                           "makes one, and its answer carries the id")
        req, path = row["request"], row["path"]
        if "map_seed" not in req:
            raise Conflict(f"plan {plan_id} was stored by an older server without its map; "
                           "plan again")
        why: list[str] = []
        if req["site_id"] != site_id or req["map_seed"] != seed or \
                req.get("size_m") != self.settings.site_size_m:
            why.append(f"it was made on site {req['site_id']} (seed {req['map_seed']}), the "
                       f"mission runs on site {site_id} (seed {seed})")
        plan_goals = [Goal(*g) for g in req["goals"]]
        if goals is not None and [g.as_tuple() for g in goals] != \
                [g.as_tuple() for g in plan_goals]:
            why.append("the goals changed since the plan was made")
        made = PlanOptions(**{k: req[k] for k in PlanOptions().to_dict()})
        if made != options:
            why.append("the plan options changed (" + "; ".join(made.differences(options)) +
                       ")")
        start = self.site_maps.suggested_start(site_id)
        if abs(req["start"][0] - start[0]) > START_TOLERANCE_M or \
                abs(req["start"][1] - start[1]) > START_TOLERANCE_M:
            why.append(f"it starts at ({req['start'][0]:.2f}, {req['start'][1]:.2f}) m, the "
                       f"rover at ({start[0]:.2f}, {start[1]:.2f}) m")
        if path.get("status") != "exact":
            why.append(f"it is {path.get('status')!r}: it does not reach every goal")
        if why:
            raise Conflict(f"plan {plan_id} is not the plan this mission would drive: "
                           f"{'; '.join(why)}. Plan again")
        return plan_goals, PlannedPath.from_dict(path)

    # ---- missions -------------------------------------------------------------------------
    def submit(self, goals: list[Goal] | None, options: MissionOptionsSpec,
               site_id: int | None = None, enqueue: bool = False,
               plan_id: int | None = None) -> int:
        """Create a mission; run it now, or queue it when ``enqueue`` and the rover is busy.

        With ``plan_id`` the mission drives that stored plan (goals None: the plan's goals)
        and re-plans only when it leaves it; without, it plans its first leg itself.

        Raises:
            Conflict: the rover is busy and ``enqueue`` is False, or the queue is full, or
                the plan is not the one this mission would drive ("plan again") (409).
            NotFound: no plan ``plan_id`` (404).
            InvalidInput / OutsideMap: bad goals or options (422).
        """
        site_id = self._check_site(site_id)
        self._check_plan_time(options.plan_time_s)
        seed = self.settings.seed if options.seed is None else options.seed
        approved: PlannedPath | None = None
        if plan_id is not None:
            if options.map_kind != "global":
                raise InvalidInput("an approved plan runs on the global map only: use map_kind "
                                   "'global', or drop plan_id to let a local-only mission plan")
            goals, approved = self.approved_plan(plan_id, site_id, seed, goals,
                                                 options.plan_options())
        if goals is not None:
            if not goals:
                raise InvalidInput("goals is empty: give at least one goal, or null for the "
                                   "site's suggested goals")
            self._check_goals(site_id, goals, options.modes, options.single_mode)
        config: dict[str, Any] = {
            "site_id": site_id, "seed": seed, "size_m": self.settings.site_size_m,
            "goals": None if goals is None else [[g.x, g.y] for g in goals],
            "modes": options.modes, "single_mode": options.single_mode,
            "map_kind": options.map_kind,
            "localizer": options.localizer, "recovery": options.recovery,
            "planner": options.planner, "plan_time_s": options.plan_time_s,
            "plan_budget": options.plan_budget, "plan_stop_at_first": options.stop_at_first,
            "max_sim_s": options.max_sim_s, "plan_id": plan_id, "mode_cost": options.mode_cost,
        }
        cfg = MissionConfig(**{**config, "goals": None if goals is None else
                               [(g.x, g.y) for g in goals]})
        cfg.validate()  # the navigator's own checks, as 422s
        with self._lock:
            if self._closed:
                raise Conflict("the server is shutting down; no new missions")
            if self._running is not None:
                rid = self._running[0]
                if not enqueue:
                    raise Conflict(
                        f"the rover is busy with mission {rid}; wait for it, cancel it "
                        f"(POST /api/v1/missions/{rid}/cancel) or send enqueue=true to queue")
                if len(self._queue) >= self.settings.max_queued_missions:
                    raise Conflict(f"the mission queue is full ({len(self._queue)} waiting); "
                                   "retry after one finishes")
            mid = self.store.create_mission(site_id, config, status="queued")
            self._queue.append(QueuedMission(mid, cfg, approved))
            self._start_next_locked()
        return mid

    def execute_goal_list(self, options: MissionOptionsSpec, plan_id: int | None = None) -> int:
        """Run a mission through the shared goal list (the console's Execute button); with
        ``plan_id`` it drives that approved plan (409 "plan again" if the list changed)."""
        goals, _ = self.goals.snapshot()
        if not goals:
            raise InvalidInput("the goal list is empty: add goals before executing")
        return self.submit(goals, options, plan_id=plan_id)

    def cancel(self, mission_id: int) -> str:
        """Cancel a queued or running mission; returns its status after the request.

        Raises:
            NotFound: no such mission. Conflict: it already ended.
        """
        row = self.store.get_mission(mission_id)
        if row is None:
            raise NotFound(f"no mission {mission_id}; GET /api/v1/missions lists them")
        with self._lock:
            for i, q in enumerate(self._queue):
                if q.mission_id == mission_id:
                    del self._queue[i]
                    self.store.finish_mission(mission_id, "cancelled", "cancelled while queued",
                                              {}, [], [], None)
                    return "cancelled"
            if self._running is not None and self._running[0] == mission_id:
                self._cancel_requested.add(mission_id)
                self._running[1].stop("cancel")  # killed after mission_stop_timeout_s
                return "cancelling"
        raise Conflict(f"mission {mission_id} already ended ({row['status']}); nothing to cancel")

    def _start_next_locked(self) -> None:
        if self._running is not None or not self._queue or self._closed:
            return
        queued = self._queue.popleft()
        mid = queued.mission_id
        run = MissionRun(queued.child_config(), wall_limit_s=self.settings.mission_wall_limit_s,
                         stop_grace_s=self.settings.mission_stop_timeout_s,
                         target=self._mission_target)
        self.store.set_status(mid, "running")
        self._running = (mid, run)
        self._last_mission_id = mid
        self._telemetry = None
        self._track.clear()
        self._plan_events = []
        run.start()
        threading.Thread(target=self._follow, args=(mid, run), name=f"mission-{mid}",
                         daemon=True).start()

    def _follow(self, mid: int, run: MissionRun) -> None:
        """Reader thread: apply the child's telemetry, then record its outcome."""
        outcome: tuple[str, Any] | None = None
        for kind, payload in run.messages():
            if kind == "live":
                self.recorder.live(mid, payload)  # the live record (committed <= 1 s)
                self._on_live(payload)
            elif kind in ("result", "error", "killed"):
                outcome = (kind, payload)
        code = run.join(self.settings.mission_stop_timeout_s)
        self.recorder.forget(mid)
        try:
            self._record(mid, outcome, code)
        except Exception:
            log.exception("could not record the outcome of mission %d", mid)
        with self._lock:
            self._running = None
            self._cancel_requested.discard(mid)
            self._start_next_locked()

    def _on_live(self, msg: LiveMessage) -> None:
        with self._lock:
            if isinstance(msg, NewPlan):
                self._plan = msg.path
                self._plan_version += 1
                if msg.event.reason != PlanReason.APPROVED:
                    self._plan_id = None  # the mission's own plan: no stored id
                self._plan_events.append(msg.event)
                return
            self._telemetry = msg
            self._telemetry_seq += 1
            p = msg.world_from_rover
            if math.isfinite(p.x + p.y + p.z):
                self._track.append((p.x, p.y, p.z))

    def _record(self, mid: int, outcome: tuple[str, Any] | None, code: int | None) -> None:
        if outcome is None:
            detail = (f"the mission process ended without a result (exit code {code}): a crash "
                      "in the simulator or planner; the server is unaffected")
            self.store.finish_mission(mid, "error", detail, {}, [], [], None)
            return
        kind, payload = outcome
        if isinstance(payload, Killed):  # told to stop, and killed past its grace
            self.store.finish_mission(mid, payload.status, payload.message, {}, [], [], None)
            return
        if kind == "error":
            self.store.finish_mission(mid, "error", str(payload), {}, [], [], None)
            return
        report = dict(payload)
        status = str(report.get("status", "error"))
        if status not in ("completed", "failed", "cancelled", "error"):
            status = "error"
        self.store.finish_mission(
            mid, status, str(report.get("message", "")), dict(report.get("metrics", {})),
            # Failure events, then each plan with its reason (kind "plan"), in time order.
            sorted(list(report.get("events", [])) + list(report.get("plan_events", [])),
                   key=lambda e: float(e.get("t_s") or 0.0)),
            list(report.get("plans", [])), report,
            failure_class=report.get("failure_class"),
        )

    def wait_idle(self, timeout_s: float) -> bool:
        """Block until no mission runs or waits (tests, shutdown). True when idle."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self._lock:
                if self._running is None and not self._queue:
                    return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        """Cancel what runs, drop the queue (marked interrupted at next start), stop workers."""
        with self._lock:
            self._closed = True
            running = self._running
            for q in self._queue:
                self.store.finish_mission(q.mission_id, "interrupted", "the server shut down before it "
                                          "started", {}, [], [], None)
            self._queue.clear()
        if running is not None:
            running[1].stop("shutdown")  # its reader kills it past mission_stop_timeout_s
            self.wait_idle(self.settings.mission_stop_timeout_s + 5.0)
            running[1].kill()
        self._planner.close()
        self.site_maps.close()
        self.recorder.close()
