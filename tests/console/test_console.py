"""The console on a real MissionManager: clicks add goals, plans are drawn, state is shared."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from server.autonomy.navigator_types import PlanReason
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import Pose
from server.console import Console
from server.mission.messages import NewPlan, PlanEvent, Telemetry
from server.mission.plan_options import PlanOptions
from tests.console.conftest import free_port


@dataclass(frozen=True)
class ClickEvent:
    """What viser hands a click callback: only a ray (viser 1.1.1)."""

    ray_origin: tuple[float, float, float]
    ray_direction: tuple[float, float, float]


def _settleable_goal(manager) -> tuple[float, float]:
    """A point the planner accepts as a goal, a few metres from the start."""
    from server.api.goal_list import Goal

    sx, sy, _ = manager.site_maps.suggested_start(manager.settings.site)
    size = manager.settings.site_size_m
    for r in (4.0, 3.0, 5.0, 2.5):
        for a in np.linspace(0, 2 * np.pi, 12, endpoint=False):
            gx, gy = sx + r * np.cos(a), sy + r * np.sin(a)
            if not (1.5 < gx < size - 1.5 and 1.5 < gy < size - 1.5):
                continue
            try:
                manager.site_maps.check_goals(manager.settings.site, [Goal(gx, gy)])
            except Exception:
                continue
            return float(gx), float(gy)
    raise AssertionError("no settleable goal near the start")


def test_click_plan_and_shared_state(manager) -> None:
    console = Console(manager, DEFAULT_SPEC, host="127.0.0.1", port=free_port())
    try:
        assert console.ready.wait(60.0)
        assert console.picker is not None
        gx, gy = _settleable_goal(manager)
        z = console.picker.pick((gx, gy, 50.0), (0.0, 0.0, -1.0))[2]
        origin = np.array([gx - 3.0, gy - 3.0, z + 5.0])
        console._on_click(ClickEvent(tuple(origin), tuple(np.array([gx, gy, z]) - origin)))
        goals, _ = manager.goals.snapshot()
        assert len(goals) == 1
        assert abs(goals[0].x - gx) < 0.05 and abs(goals[0].y - gy) < 0.05
        # A miss changes nothing and says so.
        console._on_click(ClickEvent((gx, gy, 50.0), (0.0, 0.0, 1.0)))
        assert len(manager.goals.snapshot()[0]) == 1
        assert "missed" in console.panel.status.content
        console.sync()
        assert console.panel.goal_list.content.startswith("1. (")
        # Plan through the manager (as the Plan button does); the console draws it.
        _, path = manager.plan_goal_list(PlanOptions(planner="abitstar", plan_time_s=2.0, modes=2))
        assert path.status in ("exact", "approximate")
        console.sync()
        assert console.layers.plans_drawn == 1
        # Execute drives the shown plan: made with other options than the panel's, it is
        # refused with "plan again", and the console says so (nothing starts).
        console.panel._background(console.panel._execute)
        for _ in range(100):
            if "failed" in console.panel.status.content:
                break
            time.sleep(0.05)
        assert "Plan again" in console.panel.status.content
        assert "plan_time_s: 2.0 -> 5.0" in console.panel.status.content
        assert manager.snapshot().running_id is None
        # A running mission's telemetry and re-plan (typed messages) are drawn too.
        pose = Pose(gx, gy, z + 0.8)
        manager._on_live(Telemetry(
            t_s=3.5, world_from_rover=pose, estimate=pose, tracker_state="backing",
            waypoint_index=1, goal_index=0, mode="active", speed_mps=0.1, distance_m=0.25,
            energy_kj_per_m=4.0, failures=0, recoveries=1, localization_health="ok",
            wheel4_contact_z_m=z, wheel4_planned_z_m=None, motor_current_max_a=3.0,
            motor_current_mean_a=1.0))
        manager._on_live(NewPlan(event=PlanEvent.of(3.5, PlanReason.RECOVERY, 0, gx, gy),
                                 path=path))
        console.sync()
        assert "tracker: **backing**" in console.panel.telemetry.content
        assert "recoveries: 1" in console.panel.telemetry.content
        assert "**re-plan: recovery** 3.5 s" in console.panel.telemetry.content
        assert console.layers.plans_drawn == 2
        # Another client (the REST API) clears the goal list: the console follows.
        manager.goals.clear()
        console.sync()
        assert "click the terrain" in console.panel.goal_list.content
    finally:
        console.stop()


def test_a_bad_click_and_a_bad_post_give_the_same_error(console_settings) -> None:
    """A click goes through POST /goals' service call: the same checks, the same text."""
    from fastapi.testclient import TestClient

    from server.api.app import create_app
    from server.console._console import NOT_ADDED

    with TestClient(create_app(console_settings)) as client:
        manager = client.app.state.manager  # type: ignore[attr-defined]
        console = Console(manager, DEFAULT_SPEC, host="127.0.0.1", port=free_port())
        try:
            assert console.ready.wait(120.0) and console.picker is not None

            def ray_at(x: float, y: float) -> ClickEvent:
                hit = console.picker.pick((x, y, 50.0), (0.0, 0.0, -1.0))  # type: ignore[union-attr]
                assert hit is not None, (x, y)
                origin = (hit[0] - 2.0, hit[1] - 2.0, hit[2] + 4.0)
                return ClickEvent(origin, (2.0, 2.0, -4.0))

            def both(event: ClickEvent) -> tuple[int, str, str]:
                hit = console.picker.pick(event.ray_origin, event.ray_direction)  # type: ignore[union-attr]
                assert hit is not None
                before = manager.goals.snapshot()[0]
                r = client.post("/api/v1/goals", json={"x": hit[0], "y": hit[1]})
                console._on_click(event)
                assert manager.goals.snapshot()[0] == before  # neither added it
                return r.status_code, r.json()["detail"], console.panel.status.content

            # A point of the map where the rover cannot settle (scanned by the REST call).
            bad = None
            size = console_settings.site_size_m
            for x in np.arange(0.5, size, 0.75):
                for y in np.arange(0.5, size, 1.5):
                    if console.picker.pick((x, y, 50.0), (0.0, 0.0, -1.0)) is None:
                        continue
                    r = client.post("/api/v1/goals", json={"x": float(x), "y": float(y)})
                    if r.status_code == 422:
                        bad = (float(x), float(y))
                        break
                    client.delete("/api/v1/goals")
                if bad is not None:
                    break
            assert bad is not None, "every point of the map settles"
            status, detail, shown = both(ray_at(*bad))
            assert status == 422 and detail.startswith(("GoalNotTraversable", "OutsideMap"))
            assert shown == NOT_ADDED + detail
            # A full goal list: the same refusal, word for word.
            gx, gy = _settleable_goal(manager)
            for _ in range(console_settings.max_goals):
                assert client.post("/api/v1/goals", json={"x": gx, "y": gy}).status_code == 200
            status, detail, shown = both(ray_at(gx, gy))
            assert status == 422 and "is full" in detail and shown == NOT_ADDED + detail
        finally:
            console.stop()
