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

from server.api.mission_manager import MissionOptionsSpec
from server.console._colors import legend_markdown
from server.console._overlays import SECONDS_AXIS

PLANNERS = ("abitstar", "bitstar", "aitstar", "eitstar", "rrtstar", "rrtconnect")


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
        with gui.add_folder("Mission"):
            self.modes = gui.add_dropdown("modes", ("2", "1"), initial_value="2")
            self.map_kind = gui.add_dropdown("map", ("global", "local"), initial_value="global")
            self.localizer = gui.add_dropdown("localizer", ("slam", "truth"),
                                              initial_value="slam")
            self.planner = gui.add_dropdown("planner", PLANNERS, initial_value="abitstar")
            self.plan_time = gui.add_number("plan time (s)", initial_value=3.0, min=0.5,
                                            max=60.0, step=0.5)
            self.recovery = gui.add_checkbox("recovery", initial_value=True)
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
    def _options(self) -> MissionOptionsSpec:
        return MissionOptionsSpec(
            modes=int(self.modes.value), map_kind=str(self.map_kind.value),
            localizer=str(self.localizer.value), recovery=bool(self.recovery.value),
            planner=str(self.planner.value), plan_time_s=float(self.plan_time.value))

    def _plan(self) -> str:
        _, path = self._manager.plan_goal_list(
            planner=str(self.planner.value), plan_time_s=float(self.plan_time.value),
            modes=int(self.modes.value))
        first = path.get("first_solution_s")
        return (f"plan **{path['status']}**: {path['length_m']:.1f} m, cost "
                f"{path['cost']:.1f}, first solution "
                + ("none" if first is None else f"{first:.2f} s"))

    def _execute(self) -> str:
        mid = self._manager.execute_goal_list(self._options())
        return f"mission {mid} started"

    def _cancel(self) -> str:
        running = self._manager.snapshot().running_id
        if running is None:
            return "no mission is running"
        return f"mission {running}: {self._manager.cancel(running)}"

    def _edit(self, what: str) -> None:
        goals = self._manager.goals
        try:
            k = int(self.goal_index.value) - 1
            if what == "clear":
                goals.clear()
            elif what == "remove":
                goals.remove(k)
            elif what in ("up", "down"):
                n = len(goals.snapshot()[0])
                j = k - 1 if what == "up" else k + 1
                if 0 <= k < n and 0 <= j < n:
                    order = list(range(n))
                    order[k], order[j] = order[j], order[k]
                    goals.reorder(order)
                    self.goal_index.value = j + 1  # type: ignore[misc]
            self.status.content = f"goals: {what} done"
        except Exception as exc:  # shown to the operator, the state is unchanged
            self.status.content = f"**{what} failed:** {exc}"

    def _background(self, action: Callable[[], str]) -> None:
        def run() -> None:
            self.status.content = "working..."
            try:
                self.status.content = action()
            except Exception as exc:  # typed engine/API errors carry actionable messages
                self.status.content = f"**failed:** {exc}"

        threading.Thread(target=run, name="console-action", daemon=True).start()
