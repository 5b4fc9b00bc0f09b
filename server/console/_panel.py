"""The console's control panel: goal list, mission options, buttons, telemetry, plots.

Buttons act through the MissionManager only; the panel shows, it does not own state.
Long calls (planning) run on a worker thread so the GUI stays responsive.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
import viser.uplot

from server.api.errors import error_detail
from server.api.mission_state import MissionOptionsSpec
from server.console._colors import legend_markdown
from server.console._overlays import SECONDS_AXIS
from server.mission.config import LOCALIZERS, MAP_KINDS, MissionConfig
from server.mission.messages import PlanEvent
from server.mission.plan_options import (
    MODE_COSTS,
    MODES,
    PLAN_BUDGETS,
    PLANNERS,
    SINGLE_MODES,
    PlanOptions,
)


def plans_line(events: list[PlanEvent]) -> str:
    """The running mission's plans with their reasons, e.g. "plans: approved 0.0 s,
    **re-plan: off_path** 12.5 s" (the last five)."""
    if not events:
        return "plans: none yet"
    parts = []
    for e in events[-5:]:
        label = f"**re-plan: {e.reason}**" if e.replan else str(e.reason)
        parts.append(f"{label} {e.t_s:.1f} s")
    more = f" (+{len(events) - 5} earlier)" if len(events) > 5 else ""
    return "plans: " + ", ".join(parts) + more


class ControlPanel:
    """GUI widgets bound to a MissionManager.

    Args:
        server: The viser server.
        manager: The server's MissionManager (goal list, plan, missions, telemetry).
    """

    def __init__(self, server: viser.ViserServer, manager: Any) -> None:
        self._server = server
        self._manager = manager
        gui = server.gui
        with gui.add_folder("Goals"):
            self.goal_list = gui.add_markdown("_click the terrain to add a goal_")
            self.goal_index = gui.add_number("goal #", initial_value=1, min=1, step=1)
            row = gui.add_button_group("edit", ("remove", "up", "down", "clear"))
            row.on_click(lambda ev: self._edit(str(ev.target.value)))
        settings = manager.settings
        with gui.add_folder("Mission"):  # choices and defaults: the mission model's
            self.modes = gui.add_dropdown("modes", tuple(str(m) for m in MODES),
                                          initial_value=str(PlanOptions.modes))
            self.single_mode = gui.add_dropdown("single mode", SINGLE_MODES,
                                                initial_value=PlanOptions.single_mode)
            self.map_kind = gui.add_dropdown("map", MAP_KINDS,
                                             initial_value=MissionConfig.map_kind)
            self.localizer = gui.add_dropdown("localizer", LOCALIZERS,
                                              initial_value=MissionConfig.localizer)
            self.planner = gui.add_dropdown("planner", PLANNERS,
                                            initial_value=PlanOptions.planner)
            self.plan_time = gui.add_number("plan time (s)", initial_value=PlanOptions.plan_time_s,
                                            min=settings.plan_time_min_s,
                                            max=settings.plan_time_max_s, step=0.5)
            self.plan_budget = gui.add_dropdown("plan budget", PLAN_BUDGETS,
                                                initial_value=PlanOptions.plan_budget)
            self.stop_at_first = gui.add_checkbox("stop at first solution",
                                                  initial_value=PlanOptions.stop_at_first)
            self.mode_cost = gui.add_dropdown("mode cost", MODE_COSTS,
                                              initial_value=PlanOptions.mode_cost)
            self.recovery = gui.add_checkbox("recovery", initial_value=MissionConfig.recovery)
            self.plan_button = gui.add_button("Plan")
            self.execute_button = gui.add_button("Execute")
            self.cancel_button = gui.add_button("Cancel")
            self.status = gui.add_markdown("ready")
            gui.add_markdown(legend_markdown())
        self.plan_button.on_click(lambda _: self._background(self._plan))
        self.execute_button.on_click(lambda _: self._background(self._execute))
        self.cancel_button.on_click(lambda _: self._background(self._cancel))
        with gui.add_folder("Telemetry"):
            self.telemetry = gui.add_markdown("no mission yet")
        with gui.add_folder("Plots"):
            z = np.zeros(2)
            self.wheel_plot = gui.add_uplot(
                (np.array([0.0, 1.0]), z, z),
                (viser.uplot.Series(label="t (s)"),
                 viser.uplot.Series(label="planned z (m)", stroke="blue", width=2),
                 viser.uplot.Series(label="executed z (m)", stroke="green", width=2)),
                title="wheel 4 contact height", aspect=1.6, scales=SECONDS_AXIS)
            self.speed_plot = gui.add_uplot(
                (np.array([0.0, 1.0]), z),
                (viser.uplot.Series(label="t (s)"),
                 viser.uplot.Series(label="speed (m/s)", stroke="purple", width=2)),
                title="speed", aspect=2.0, scales=SECONDS_AXIS)
            self.current_plot = gui.add_uplot(
                (np.array([0.0, 1.0]), z, z),
                (viser.uplot.Series(label="t (s)"),
                 viser.uplot.Series(label="max |I| (A)", stroke="red", width=2),
                 viser.uplot.Series(label="mean |I| (A)", stroke="orange", width=2)),
                title="motor currents", aspect=2.0, scales=SECONDS_AXIS)

    # ---- actions (all through the manager) ----------------------------------------------
    def plan_options(self) -> PlanOptions:
        """The plan options the widgets show (the same for Plan and Execute)."""
        return PlanOptions(planner=str(self.planner.value), plan_time_s=float(self.plan_time.value),
                           plan_budget=str(self.plan_budget.value), modes=int(self.modes.value),
                           single_mode=str(self.single_mode.value),
                           stop_at_first=bool(self.stop_at_first.value),
                           mode_cost=str(self.mode_cost.value))

    def options(self) -> MissionOptionsSpec:
        """The mission options the widgets show."""
        p = self.plan_options()
        return MissionOptionsSpec(
            modes=p.modes, single_mode=p.single_mode, map_kind=str(self.map_kind.value),
            localizer=str(self.localizer.value), recovery=bool(self.recovery.value),
            planner=p.planner, plan_time_s=p.plan_time_s, plan_budget=p.plan_budget,
            stop_at_first=p.stop_at_first, mode_cost=p.mode_cost)

    def _plan(self) -> str:
        plan_id, path = self._manager.plan_goal_list(self.plan_options())
        first = path.first_solution_s
        return (f"plan {plan_id} **{path.status}**: {path.length_m:.1f} m, cost "
                f"{path.cost:.1f}, first solution "
                + ("none" if first is None else f"{first:.2f} s") + "; Execute drives it")

    def _execute(self) -> str:
        """Execute the shown plan (if the operator planned): 409 "plan again" when the goals
        or options changed since; with no plan the mission plans first."""
        plan_id = self._manager.snapshot(with_track=False).plan_id
        mid = self._manager.execute_goal_list(self.options(), plan_id)
        on = f"drives plan {plan_id}" if plan_id is not None else "plans its first leg"
        return f"mission {mid} started: it {on}"

    def _cancel(self) -> str:
        running = self._manager.snapshot().running_id
        if running is None:
            return "no mission is running"
        return f"mission {running}: {self._manager.cancel(running)}"

    def _edit(self, what: str) -> None:
        manager = self._manager  # the service calls the REST goal routes make
        try:
            k = int(self.goal_index.value) - 1
            if what == "clear":
                manager.clear_goals()
            elif what == "remove":
                manager.remove_goal(k)
            elif what in ("up", "down"):
                n = len(manager.snapshot(with_track=False).goals)
                j = k - 1 if what == "up" else k + 1
                if 0 <= k < n and 0 <= j < n:
                    order = list(range(n))
                    order[k], order[j] = order[j], order[k]
                    manager.reorder_goals(order)
                    self.goal_index.value = j + 1  # type: ignore[misc]
            self.status.content = f"goals: {what} done"
        except Exception as exc:  # shown to the operator, the state is unchanged
            self.status.content = f"**{what} failed:** {error_detail(exc)[1]}"

    def _background(self, action: Callable[[], str]) -> None:
        def run() -> None:
            self.status.content = "working..."
            try:
                self.status.content = action()
            except Exception as exc:  # typed engine/API errors carry actionable messages
                self.status.content = f"**failed:** {error_detail(exc)[1]}"

        threading.Thread(target=run, name="console-action", daemon=True).start()
