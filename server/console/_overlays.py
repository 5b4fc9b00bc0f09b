"""What the autonomy sees, drawn over the scene: failure and recovery markers, the
navigator's keep-outs as discs, the localizer's estimate beside the true pose, a follow-the-rover camera, the planner's best cost over its
planning time, and the mission history.

Everything comes from the manager's typed telemetry, plan and store (the console owns no mission state):
a disengagement or a recovery is the moment its telemetry counter goes up, marked where the
rover (truth) was then. Frames: G, z up, metres.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
import viser.uplot

from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut
from server.autonomy.transforms import Pose
from server.mission.messages import PlanProgress, Telemetry

FAILURE_COLOR = (235, 40, 40)
RECOVERY_COLOR = (40, 200, 120)
ESTIMATE_COLOR = (250, 210, 40)
KEEP_OUT_COLOR = (255, 90, 30)
HISTORY_ROWS = 8
FOLLOW_BACK_M, FOLLOW_UP_M = 6.0, 4.0  # follow camera: behind and above R (m)
SECONDS_AXIS: dict[str, viser.uplot.Scale] = {"x": {"time": False}}  # type: ignore[typeddict-item]
"""uPlot scales for plots over seconds (uPlot's default x axis reads UNIX dates)."""


@dataclass(frozen=True)
class Marker:
    """A labelled event on the map: ``kind`` is "disengagement" or "recovery"."""

    kind: str
    label: str
    x: float
    y: float
    z: float


def new_markers(prev: dict[str, int], tel: Telemetry) -> list[Marker]:
    """Markers for the counters that went up since ``prev`` (updated in place)."""
    pose = tel.world_from_rover
    out = []
    for counter, kind, n in (("failures", "disengagement", tel.failures),
                             ("recoveries", "recovery", tel.recoveries)):
        if n > prev.get(counter, 0):
            out.append(Marker(kind, f"{kind} {n} (t={tel.t_s:.0f} s)", pose.x, pose.y, pose.z))
            prev[counter] = n
    return out


def follow_view(world_from_rover: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at) behind and above R, looking along its heading."""
    _, _, yaw = world_from_rover.rpy()
    p = np.asarray(world_from_rover.position, float)
    back = np.array([-math.cos(yaw), -math.sin(yaw), 0.0]) * FOLLOW_BACK_M
    return p + back + np.array([0.0, 0.0, FOLLOW_UP_M]), p


def estimate_error_m(tel: Telemetry) -> float | None:
    """Horizontal distance between the localizer's estimate and the true pose (m), None
    when either is not finite."""
    a, b = tel.estimate, tel.world_from_rover
    d = math.hypot(a.x - b.x, a.y - b.y)
    return d if math.isfinite(d) else None


def cost_steps(history: list[tuple[float, float]],
               plan_time_s: float | None) -> tuple[np.ndarray, np.ndarray] | None:
    """(t, best cost) as a step curve from the plan's improvements ``(t_s, cost)``, held to
    the budget's end."""
    pts = [(t, c) for t, c in history if math.isfinite(t) and math.isfinite(c)]
    if not pts:
        return None
    t, c = [], []
    for k, (tk, ck) in enumerate(pts):
        if k:
            t.append(tk)
            c.append(pts[k - 1][1])
        t.append(tk)
        c.append(ck)
    end = max(float(plan_time_s or 0.0), t[-1])
    if end > t[-1]:
        t.append(end)
        c.append(c[-1])
    return np.asarray(t, float), np.asarray(c, float)


def plan_summary(plan: PlannedPath) -> str:
    """One rounded line: status, length, cost, time to the first solution, improvements."""
    def num(v: float | None, fmt: str) -> str:
        return "n/a" if v is None or not math.isfinite(v) else format(v, fmt)

    n = len(plan.history)
    return (f"**{plan.status}**: {num(plan.length_m, '.1f')} m, cost {num(plan.cost, '.1f')}, "
            f"first solution {num(plan.first_solution_s, '.2f')} s, {n} improvement"
            + ("" if n == 1 else "s"))


def history_markdown(missions: list[dict[str, Any]], api_base: str) -> str:
    """The latest missions, one line each, with a link to each report."""
    if not missions:
        return "_no missions yet_"
    lines = []
    for m in missions[:HISTORY_ROWS]:
        dist = (m.get("metrics") or {}).get("distance_m")
        d = "" if dist is None else f", {dist:.1f} m"
        link = (f" [report]({api_base}/api/v1/missions/{m['id']}/report)"
                if m.get("has_report") else "")
        lines.append(f"- #{m['id']} site {m['site_id']}: **{m['status']}**{d}{link}")
    return "\n".join(lines)


class Overlays:
    """Scene nodes and panel rows for markers, the estimate, the camera and the history.

    Args:
        server: The viser server.
        api_base: Base URL of the REST API (for the report links), e.g. ``http://127.0.0.1:8000``.
    """

    def __init__(self, server: viser.ViserServer, api_base: str) -> None:
        self._server = server
        self.api_base = api_base
        self.markers: list[Marker] = []
        self._counters: dict[str, int] = {}
        self._mission: int | None = None
        self._nodes: list[Any] = []
        self._estimate: Any = None
        self._keep_outs: list[tuple[float, float, float]] = []
        self._keep_out_nodes: list[Any] = []
        self._follow: set[int] = set()
        self._lock = threading.Lock()
        with server.gui.add_folder("Planner"):
            self.plan_summary = server.gui.add_markdown("_no plan yet_")
            self.cost_plot = server.gui.add_uplot(
                (np.array([0.0, 1.0]), np.zeros(2)),
                (viser.uplot.Series(label="t (s)"),
                 viser.uplot.Series(label="best cost", stroke="teal", width=2)),
                title="best cost while planning", aspect=2.0, scales=SECONDS_AXIS)
        with server.gui.add_folder("History"):
            self.history = server.gui.add_markdown("_no missions yet_")
        server.on_client_connect(self._add_follow_toggle)

    # ---- per-browser follow camera ------------------------------------------------------------
    def _add_follow_toggle(self, client: Any) -> None:
        """Each browser has its own toggle (a view setting, so viewers have one too)."""
        box = client.gui.add_checkbox("follow rover", initial_value=False)

        @box.on_update
        def _(_: Any) -> None:
            with self._lock:
                (self._follow.add if box.value else self._follow.discard)(client.client_id)

    def follow(self, world_from_rover: Pose) -> int:
        """Point every following browser's camera at R; returns how many follow."""
        position, look_at = follow_view(world_from_rover)
        clients = self._server.get_clients()
        with self._lock:
            following = [c for cid, c in clients.items() if cid in self._follow]
        for client in following:
            with client.atomic():
                client.camera.position = tuple(position)
                client.camera.look_at = tuple(look_at)
        return len(following)

    # ---- markers and estimate -------------------------------------------------------------------
    def telemetry(self, tel: Telemetry, mission_id: int | None) -> None:
        """Add the markers this message implies; move the estimate; follow the rover."""
        if mission_id is not None and mission_id != self._mission:
            self._mission = mission_id
            self._counters = {}
            self.markers = []
            for node in self._nodes:
                node.remove()
            self._nodes = []
        scene = self._server.scene
        for m in new_markers(self._counters, tel):
            k = len(self.markers)
            self.markers.append(m)
            color = FAILURE_COLOR if m.kind == "disengagement" else RECOVERY_COLOR
            self._nodes.append(scene.add_icosphere(f"/events/e{k}", radius=0.18, color=color,
                                                   position=(m.x, m.y, m.z + 0.6)))
            self._nodes.append(scene.add_label(f"/events/e{k}_label", m.label,
                                               position=(m.x, m.y, m.z + 1.0)))
        self.show_keep_outs(tel.keep_outs)
        pose = tel.estimate
        if math.isfinite(pose.x + pose.y + pose.z):
            if self._estimate is None:
                self._estimate = scene.add_frame("/estimate", axes_length=0.6, axes_radius=0.03)
                scene.add_icosphere("/estimate/dot", radius=0.1, color=ESTIMATE_COLOR,
                                    position=(0.0, 0.0, 0.45))
                scene.add_label("/estimate/label", "estimate", position=(0.0, 0.0, 0.7))
            self._estimate.position = tuple(pose.position)
            self._estimate.wxyz = tuple(pose.quat_wxyz)
        self.follow(tel.world_from_rover)

    def show_keep_outs(self, keep_outs: list[KeepOut]) -> None:
        """The navigator's keep-outs as translucent discs at their tops (redrawn on change)."""
        keep_outs = [k for k in keep_outs if math.isfinite(k.x + k.y + k.radius_m)]
        discs = [(k.x, k.y, k.radius_m) for k in keep_outs]
        if discs == self._keep_outs:
            return
        for node in self._keep_out_nodes:
            node.remove()
        self._keep_out_nodes = []
        scene = self._server.scene
        for i, (k, (x, y, r)) in enumerate(zip(keep_outs, discs, strict=False)):
            z = k.z_top_m if math.isfinite(k.z_top_m) else 0.0
            self._keep_out_nodes.append(scene.add_cylinder(
                f"/keep_outs/k{i}", radius=r, height=0.06, color=KEEP_OUT_COLOR, opacity=0.45,
                position=(x, y, z + 0.03), cast_shadow=False))
            self._keep_out_nodes.append(scene.add_label(
                f"/keep_outs/k{i}_label", f"keep-out {i + 1}: {k.kind or '?'}",
                position=(x, y, z + 0.4)))
        self._keep_outs = discs

    def show_progress(self, planning: bool, points: list[PlanProgress]) -> None:
        """While a plan runs: its best cost so far over planning time, per leg."""
        if not planning:
            return
        if not points:
            self.plan_summary.content = "planning... no solution yet"
            return
        steps = cost_steps([(p.t_s, p.cost) for p in points], None)
        if steps is not None:
            self.cost_plot.data = steps
        last = points[-1]
        self.plan_summary.content = (f"planning... leg {last.leg + 1}: best cost "
                                     f"{last.cost:.1f} after {last.t_s:.1f} s")

    def show_plan(self, plan: PlannedPath | None) -> None:
        """The plan's best cost over planning time (each improvement) and a rounded summary."""
        if plan is None:
            return
        steps = cost_steps(plan.history, plan.plan_time_s)
        if steps is not None:
            self.cost_plot.data = steps
        self.plan_summary.content = plan_summary(plan)

    def show_history(self, missions: list[dict[str, Any]]) -> None:
        self.history.content = history_markdown(missions, self.api_base)
