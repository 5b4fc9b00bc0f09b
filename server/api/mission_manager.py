"""MissionManager: the one simulated rover of a server, its mission queue and shared state.

Every client (REST, websocket, the viser console, other browsers) goes through one manager,
so all of them see the same goal list, current plan, running mission and telemetry. Missions
run one at a time, each in its own process (:class:`MissionRun`); planning runs in a worker
process (:class:`PlanWorker`). Readers take :meth:`MissionManager.snapshot`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from server.api.errors import Conflict, NotFound
from server.api.goal_list import Goal, GoalList
from server.api.mission_worker import Killed, MissionRun, MissionTarget, mission_child
from server.api.plan_worker import PlanJob, PlanWorker
from server.api.recorder import Recorder
from server.api.settings import Settings
from server.api.site_maps import SiteMaps
from server.api.store import Store, json_safe
from server.autonomy.errors import InvalidInput
from server.mission.config import MissionConfig

log = logging.getLogger(__name__)
TRACK_KEEP = 5000  # live track points kept in memory for the console


@dataclass
class MissionOptionsSpec:
    """Engine-side mission options (the API's MissionOptions without pydantic).

    Defaults are the navigator's own (:class:`MissionConfig`), so they live in one place.
    """

    modes: int = MissionConfig.modes
    single_mode: str = MissionConfig.single_mode
    map_kind: str = MissionConfig.map_kind
    localizer: str = MissionConfig.localizer
    recovery: bool = MissionConfig.recovery
    planner: str = MissionConfig.planner
    plan_time_s: float = MissionConfig.plan_time_s
    max_sim_s: float = MissionConfig.max_sim_s
    seed: int | None = None


@dataclass
class Snapshot:
    """A consistent copy of the manager's state for readers (console, websocket, REST).

    Attributes:
        goals, goals_version: The shared goal list and its change counter.
        plan: The current planned path (PlannedPath.to_dict()) or None.
        plan_version: Bumped on every new plan (operator plan or a mission's re-plan).
        running_id: Id of the running mission, or None.
        queued_ids: Missions waiting, in order.
        telemetry: Latest telemetry dict of the running (or last) mission, or None.
        telemetry_seq: Bumped on every telemetry message.
        track: Executed (x, y, z) of the running (or last) mission, in G (m).
        last_mission_id: The most recent mission this server ran.
    """

    goals: list[Goal]
    goals_version: int
    plan: dict[str, Any] | None
    plan_version: int
    running_id: int | None
    queued_ids: list[int]
    telemetry: dict[str, Any] | None
    telemetry_seq: int
    track: list[tuple[float, float, float]] = field(default_factory=list)
    last_mission_id: int | None = None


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
        self._queue: deque[tuple[int, dict[str, Any]]] = deque()
        self._running: tuple[int, MissionRun] | None = None
        self._cancel_requested: set[int] = set()
        self._plan: dict[str, Any] | None = None
        self._plan_version = 0
        self._telemetry: dict[str, Any] | None = None
        self._telemetry_seq = 0
        self._track: deque[tuple[float, float, float]] = deque(maxlen=TRACK_KEEP)
        self._last_mission_id: int | None = None
        self._closed = False
        self._progress: list[dict[str, Any]] = []  # best-cost improvements of the latest plan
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
                queued_ids=[mid for mid, _ in self._queue], telemetry=self._telemetry,
                telemetry_seq=self._telemetry_seq,
                track=list(self._track) if with_track else [],
                last_mission_id=self._last_mission_id,
            )

    def mission(self, mission_id: int) -> dict[str, Any]:
        """The stored mission plus live telemetry while it runs. Raises NotFound."""
        row = self.store.get_mission(mission_id)
        if row is None:
            raise NotFound(f"no mission {mission_id}; GET /api/v1/missions lists them")
        with self._lock:
            if self._last_mission_id == mission_id and self._telemetry is not None:
                row["telemetry"] = self._telemetry
        return row

    # ---- validation -----------------------------------------------------------------------
    def _check_site(self, site_id: int | None) -> int:
        site_id = self.settings.site if site_id is None else site_id
        self.site_maps.check_site_id(site_id)
        return site_id

    def _check_goals(self, site_id: int, goals: list[Goal], modes: int,
                     single_mode: str = MissionConfig.single_mode) -> None:
        if len(goals) > self.settings.max_goals:
            raise InvalidInput(f"{len(goals)} goals given; at most {self.settings.max_goals} "
                               "are allowed (ROVER_MAX_GOALS)")
        self.site_maps.check_goals(site_id, goals, modes=modes, single_mode=single_mode)

    def _check_plan_time(self, plan_time_s: float) -> None:
        lo, hi = self.settings.plan_time_min_s, self.settings.plan_time_max_s
        if not lo <= plan_time_s <= hi:
            raise InvalidInput(f"plan_time_s {plan_time_s} s is outside the allowed range "
                               f"[{lo}, {hi}] s; pick a value within it")

    # ---- planning -------------------------------------------------------------------------
    def plan(
        self,
        goals: list[Goal],
        site_id: int | None = None,
        start: tuple[float, float, float] | None = None,
        planner: str = "abitstar",
        plan_time_s: float = 2.0,
        modes: int = 2,
        stop_at_first: bool = False,
        seed: int = 0,
        single_mode: str = MissionConfig.single_mode,
    ) -> tuple[int, dict[str, Any]]:
        """Plan start -> goals in the worker (blocking: call off the event loop).

        Returns:
            (stored plan id, PlannedPath.to_dict()); the path becomes the current plan.
        Raises:
            InvalidInput / OutsideMap / GoalNotTraversable: bad request (422).
            Unavailable: the map is still building or the worker died (503).
        """
        site_id = self._check_site(site_id)
        if not goals:
            raise InvalidInput("no goals to plan to: add at least one goal")
        self._check_plan_time(plan_time_s)
        self._check_goals(site_id, goals, modes, single_mode)
        if start is None:
            start = self.site_maps.suggested_start(site_id)
        self.site_maps.check_goals(site_id, [Goal(*start)], what="start", modes=modes,
                                   single_mode=single_mode)
        job = PlanJob(
            site_id=site_id, seed=self.settings.seed, size_m=self.settings.site_size_m,
            start=start, goals=tuple(g.as_tuple() for g in goals), planner=planner,
            time_s=plan_time_s, modes=modes, stop_at_first=stop_at_first, plan_seed=seed,
            single_mode=single_mode,
        )
        with self._lock:
            self._progress, self._planning = [], True
            self._progress_version += 1
        try:
            path = dict(json_safe(self._planner.plan(job, self._on_plan_progress)))
        finally:
            with self._lock:
                self._planning = False
                self._progress_version += 1
        request = {"site_id": site_id, "start": list(start), "goals": [list(g.as_tuple())
                   for g in goals], "planner": planner, "plan_time_s": plan_time_s,
                   "modes": modes, "single_mode": single_mode, "stop_at_first": stop_at_first,
                   "seed": seed}
        plan_id = self.store.save_plan(request, path)
        with self._lock:
            self._plan = path
            self._plan_version += 1
        return plan_id, path

    def _on_plan_progress(self, point: dict[str, Any]) -> None:
        with self._lock:
            self._progress.append(point)
            self._progress_version += 1

    def plan_progress(self) -> tuple[int, bool, list[dict[str, Any]]]:
        """(version, planning now, ``{"leg", "cost", "t_s"}`` improvements of the latest plan)."""
        with self._lock:
            return self._progress_version, self._planning, list(self._progress)

    def plan_goal_list(self, planner: str = "abitstar", plan_time_s: float = 2.0,
                       modes: int = 2) -> tuple[int, dict[str, Any]]:
        """Plan through the shared goal list (the console's Plan button)."""
        goals, _ = self.goals.snapshot()
        return self.plan(goals, planner=planner, plan_time_s=plan_time_s, modes=modes,
                         seed=self.settings.seed)

    # ---- missions -------------------------------------------------------------------------
    def submit(self, goals: list[Goal] | None, options: MissionOptionsSpec,
               site_id: int | None = None, enqueue: bool = False) -> int:
        """Create a mission; run it now, or queue it when ``enqueue`` and the rover is busy.

        Raises:
            Conflict: the rover is busy and ``enqueue`` is False, or the queue is full (409).
            InvalidInput / OutsideMap: bad goals or options (422).
        """
        site_id = self._check_site(site_id)
        self._check_plan_time(options.plan_time_s)
        if goals is not None:
            if not goals:
                raise InvalidInput("goals is empty: give at least one goal, or null for the "
                                   "site's suggested goals")
            self._check_goals(site_id, goals, options.modes, options.single_mode)
        config: dict[str, Any] = {
            "site_id": site_id, "seed": self.settings.seed if options.seed is None
            else options.seed, "size_m": self.settings.site_size_m,
            "goals": None if goals is None else [[g.x, g.y] for g in goals],
            "modes": options.modes, "single_mode": options.single_mode,
            "map_kind": options.map_kind,
            "localizer": options.localizer, "recovery": options.recovery,
            "planner": options.planner, "plan_time_s": options.plan_time_s,
            "max_sim_s": options.max_sim_s,
        }
        MissionConfig(**config).validate()  # the navigator's own checks, as 422s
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
            self._queue.append((mid, config))
            self._start_next_locked()
        return mid

    def execute_goal_list(self, options: MissionOptionsSpec) -> int:
        """Run a mission through the shared goal list (the console's Execute button)."""
        goals, _ = self.goals.snapshot()
        if not goals:
            raise InvalidInput("the goal list is empty: add goals before executing")
        return self.submit(goals, options)

    def cancel(self, mission_id: int) -> str:
        """Cancel a queued or running mission; returns its status after the request.

        Raises:
            NotFound: no such mission. Conflict: it already ended.
        """
        row = self.store.get_mission(mission_id)
        if row is None:
            raise NotFound(f"no mission {mission_id}; GET /api/v1/missions lists them")
        with self._lock:
            for i, (mid, _) in enumerate(self._queue):
                if mid == mission_id:
                    del self._queue[i]
                    self.store.finish_mission(mid, "cancelled", "cancelled while queued",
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
        mid, config = self._queue.popleft()
        run = MissionRun(config, wall_limit_s=self.settings.mission_wall_limit_s,
                         stop_grace_s=self.settings.mission_stop_timeout_s,
                         target=self._mission_target)
        self.store.set_status(mid, "running")
        self._running = (mid, run)
        self._last_mission_id = mid
        self._telemetry = None
        self._track.clear()
        run.start()
        threading.Thread(target=self._follow, args=(mid, run), name=f"mission-{mid}",
                         daemon=True).start()

    def _follow(self, mid: int, run: MissionRun) -> None:
        """Reader thread: apply the child's telemetry, then record its outcome."""
        outcome: tuple[str, Any] | None = None
        for kind, payload in run.messages():
            if kind == "telemetry":
                self.recorder.telemetry(mid, payload)  # the live record (committed <= 1 s)
                self._on_telemetry(payload)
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

    def _on_telemetry(self, tel: dict[str, Any]) -> None:
        with self._lock:
            new_plan = tel.pop("new_plan", None)
            self._telemetry = tel
            self._telemetry_seq += 1
            pose = tel.get("world_from_rover") or {}
            if all(isinstance(pose.get(k), float | int) for k in ("x", "y", "z")):
                self._track.append((float(pose["x"]), float(pose["y"]), float(pose["z"])))
            if new_plan is not None:
                self._plan = new_plan
                self._plan_version += 1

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
            list(report.get("events", [])), list(report.get("plans", [])), report,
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
            for mid, _ in self._queue:
                self.store.finish_mission(mid, "interrupted", "the server shut down before it "
                                          "started", {}, [], [], None)
            self._queue.clear()
        if running is not None:
            running[1].stop("shutdown")  # its reader kills it past mission_stop_timeout_s
            self.wait_idle(self.settings.mission_stop_timeout_s + 5.0)
            running[1].kill()
        self._planner.close()
        self.recorder.close()
