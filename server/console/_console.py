"""The viser operator console: one scene shared by every browser, driven by a MissionManager.

Access goes through :class:`server.console._auth.ConsoleGate` (Host and Origin checks; with a
token, a read-only view until the browser logs in).

A sync thread polls ``manager.snapshot()`` at 10 Hz and redraws only what changed (goal list,
plan, telemetry), so what one browser does, every browser sees.
"""

from __future__ import annotations

import logging
import math
import threading
from collections import deque
from typing import Any

import numpy as np

from server.api.errors import error_detail
from server.api.security import WILDCARD_HOSTS, allowed_hosts
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose
from server.console._auth import ConsoleGate, start_gated_server
from server.console._display_mesh import display_mesh
from server.console._overlays import HISTORY_ROWS, Overlays, estimate_error_m
from server.console._panel import ControlPanel, plans_line
from server.console._picking import GoalPicker
from server.console._scene import SceneLayers
from server.mission.messages import PlanEvent, Telemetry

log = logging.getLogger(__name__)
PLOT_KEEP = 600  # telemetry samples kept for the plots
NOT_ADDED = "**goal not added:** "
"""The status line of a refused click, before the error's text (POST /goals' ``detail``)."""


class Console:
    """The 3-D console.

    Args:
        manager: The server's MissionManager.
        spec: The rover (drawn from it).
        host: Bind address of the viser server.
        port: Port of the viser server.
        rate_hz: Scene sync rate (Hz).
    """

    def __init__(self, manager: Any, spec: RoverSpec, host: str = "127.0.0.1",
                 port: int = 8080, rate_hz: float = 10.0) -> None:
        self.manager = manager
        self.spec = spec
        settings = manager.settings
        hosts = allowed_hosts(settings) | ({host.lower()} if host not in WILDCARD_HOSTS
                                           else frozenset())
        self.gate = ConsoleGate(settings.token, hosts, tuple(settings.cors_origins))
        self.server = start_gated_server(self.gate, host, port)
        self.server.scene.set_up_direction("+z")
        self.layers = SceneLayers(self.server, spec)
        self.panel = ControlPanel(self.server, manager)
        shown = "127.0.0.1" if settings.host in WILDCARD_HOSTS else settings.host
        self.overlays = Overlays(self.server, f"http://{shown}:{settings.port}")
        self.picker: GoalPicker | None = None
        self.ready = threading.Event()
        self._period_s = 1.0 / rate_hz
        self._stop = threading.Event()
        self._sync_lock = threading.Lock()
        self._seen: dict[str, Any] = {"goals": -1, "plan": -1, "telemetry": -1, "history": None,
                                  "progress": -1}
        self._plots: deque[tuple[float, float, float, float, float, float]] = deque(
            maxlen=PLOT_KEEP)
        self.server.scene.on_click()(self._on_click)
        self._thread = threading.Thread(target=self._run, name="console-sync", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}/"

    # ---- clicks ---------------------------------------------------------------------------
    def _on_click(self, event: Any) -> None:
        if self.picker is None:
            return
        hit = self.picker.pick(event.ray_origin, event.ray_direction)
        if hit is None:
            self.panel.status.content = "click missed the terrain"
            return
        try:  # the service call POST /goals makes: the same settle check, the same errors
            self.manager.add_goal(hit[0], hit[1])
            self.panel.status.content = f"goal added at ({hit[0]:.2f}, {hit[1]:.2f}) m"
        except Exception as exc:  # typed errors carry the reason and what to do
            self.panel.status.content = f"{NOT_ADDED}{error_detail(exc)[1]}"

    # ---- sync loop ------------------------------------------------------------------------
    def _load_terrain(self) -> None:
        site = self.manager.terrain_view()  # the service's view: mesh, side, rover start
        self.picker = GoalPicker(site.vertices, site.triangles)
        self.layers.terrain(display_mesh(site.vertices, site.triangles))
        cx = cy = site.size_m / 2.0
        cam = self.server.initial_camera
        cam.position = (cx - 0.55 * site.size_m, cy - 0.55 * site.size_m, 0.45 * site.size_m)
        cam.look_at = (cx, cy, 0.0)
        start = site.start
        z0 = self._terrain_z(start[0], start[1])
        self.layers.rover(Pose.from_xyz_rpy(start[0], start[1], z0 - self.spec.contact_z_nominal_m
                                            + self.spec.wheel_radius_m * 0, 0, 0, start[2]))

    def _terrain_z(self, x: float, y: float) -> float:
        assert self.picker is not None
        hit = self.picker.pick((x, y, 100.0), (0.0, 0.0, -1.0))
        return 0.0 if hit is None else hit[2]

    def _run(self) -> None:
        try:
            self._load_terrain()
        except Exception:
            log.exception("console: could not load the terrain")
        self.ready.set()
        while not self._stop.wait(self._period_s):
            try:
                self.sync()
            except Exception:
                log.exception("console: sync failed")

    def sync(self) -> None:
        """Redraw whatever changed in the manager since the last call (one caller at a time:
        a call returns after the sync thread's drawing, so it sees what was drawn)."""
        with self._sync_lock:
            self._sync()

    def _sync(self) -> None:
        snap = self.manager.snapshot()
        if snap.goals_version != self._seen["goals"]:
            self._seen["goals"] = snap.goals_version
            self._draw_goals(snap.goals)
        if snap.plan_version != self._seen["plan"]:
            self._seen["plan"] = snap.plan_version
            self.layers.plan(snap.plan)
            self.overlays.show_plan(snap.plan)
        if snap.telemetry_seq != self._seen["telemetry"] and snap.telemetry is not None:
            self._seen["telemetry"] = snap.telemetry_seq
            self._draw_telemetry(snap.telemetry, snap.track, snap.running_id, snap.plan_events)
            self.overlays.telemetry(snap.telemetry, snap.last_mission_id)
        version, planning, points = self.manager.plan_progress()
        if version != self._seen["progress"]:
            self._seen["progress"] = version
            self.overlays.show_progress(planning, points)
        history = (snap.running_id, snap.last_mission_id, tuple(snap.queued_ids))
        if history != self._seen["history"]:
            self._seen["history"] = history
            self.overlays.show_history(self.manager.store.list_missions(HISTORY_ROWS))

    def _draw_goals(self, goals: list[Any]) -> None:
        pts = [(g.x, g.y, self._terrain_z(g.x, g.y) if self.picker else 0.0) for g in goals]
        self.layers.goals(pts)
        lines = [f"{k + 1}. ({g.x:.2f}, {g.y:.2f}) m" for k, g in enumerate(goals)]
        self.panel.goal_list.content = "\n".join(lines) if lines else "_click the terrain_"

    def _draw_telemetry(self, tel: Telemetry, track: list[Any], running: int | None,
                        plan_events: list[PlanEvent]) -> None:
        self.layers.rover(tel.world_from_rover)
        self.layers.track(track)
        self.panel.telemetry.content = "\n".join([
            f"mission: {running if running is not None else 'ended'}",
            f"t: {tel.t_s:.1f} s, tracker: **{tel.tracker_state}**, mode: {tel.mode}",
            f"distance: {tel.distance_m:.2f} m, energy: {tel.energy_kj_per_m:.1f} kJ/m",
            f"disengagements: {tel.failures}, recoveries: {tel.recoveries}",
            f"localization: {tel.localization_health}" + (
                "" if (err := estimate_error_m(tel)) is None
                else f", estimate {err:.2f} m from truth"),
            plans_line(plan_events),
        ])
        planned = tel.wheel4_planned_z_m
        self._plots.append((
            tel.t_s, math.nan if planned is None else planned, tel.wheel4_contact_z_m,
            tel.speed_mps, tel.motor_current_max_a, tel.motor_current_mean_a))
        if len(self._plots) >= 2:
            a = np.asarray(self._plots, float).T
            self.panel.wheel_plot.data = (a[0], a[1], a[2])
            self.panel.speed_plot.data = (a[0], a[3])
            self.panel.current_plot.data = (a[0], a[4], a[5])

    def stop(self) -> None:
        """Stop the sync thread and the viser server."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.server.stop()


def start_console(manager: Any, spec: RoverSpec, host: str, port: int) -> Console:
    """Start the console on ``host:port`` (used by ``rover serve``); returns a handle with stop()."""
    return Console(manager, spec, host=host, port=port)
