"""Overlays: failure/recovery markers from telemetry counters, the estimate beside the truth,
the follow camera's view, the mission history with report links."""

from __future__ import annotations

import math
import threading
import time

import pytest

from server.autonomy.path import PlannedPath
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import Pose
from server.console import Console
from server.console._overlays import (
    cost_steps,
    estimate_error_m,
    follow_view,
    history_markdown,
    new_markers,
    plan_summary,
)
from server.mission.messages import PlanProgress, Telemetry
from server.mission.plan_options import PlanOptions
from tests.console.conftest import free_port
from tests.console.test_console import _settleable_goal


def _tel(t: float, x: float, failures: int = 0, recoveries: int = 0,
         keep_outs: list[KeepOut] | None = None) -> Telemetry:
    return Telemetry(t_s=t, world_from_rover=Pose(x, 2.0, 0.3), estimate=Pose(x + 0.3, 2.4, 0.3),
                     tracker_state="drive", waypoint_index=0, goal_index=0, mode="passive",
                     speed_mps=0.2, distance_m=x, energy_kj_per_m=1.234, failures=failures,
                     recoveries=recoveries, localization_health="ok", wheel4_contact_z_m=0.0,
                     wheel4_planned_z_m=None, motor_current_max_a=1.0, motor_current_mean_a=0.5,
                     keep_outs=keep_outs or [])


def test_markers_are_the_counter_increments() -> None:
    prev: dict[str, int] = {}
    assert new_markers(prev, _tel(1.0, 1.0)) == []
    (m,) = new_markers(prev, _tel(12.4, 3.0, failures=1))
    assert (m.kind, m.label, m.x, m.y) == ("disengagement", "disengagement 1 (t=12 s)", 3.0, 2.0)
    assert new_markers(prev, _tel(13.0, 3.0, failures=1)) == []  # no new event
    kinds = [m.kind for m in new_markers(prev, _tel(20.0, 4.0, failures=2, recoveries=1))]
    assert kinds == ["disengagement", "recovery"]


def test_estimate_error_and_follow_view() -> None:
    assert estimate_error_m(_tel(0.0, 1.0)) == pytest.approx(0.5)
    lost = _tel(0.0, 1.0)
    lost.estimate = Pose(math.nan, 0.0, 0.0)
    assert estimate_error_m(lost) is None
    pos, look = follow_view(Pose.from_xyz_rpy(1.0, 2.0, 0.5, 0.0, 0.0, math.pi / 2))
    assert look.tolist() == pytest.approx([1.0, 2.0, 0.5])
    assert pos.tolist() == pytest.approx([1.0, -4.0, 4.5])  # 6 m behind, 4 m up


def test_history_links_each_report() -> None:
    md = history_markdown([
        {"id": 3, "site_id": 1, "status": "completed", "has_report": True,
         "metrics": {"distance_m": 12.345}},
        {"id": 2, "site_id": 1, "status": "interrupted", "has_report": False, "metrics": {}}],
        "http://127.0.0.1:8000")
    assert md.splitlines() == [
        "- #3 site 1: **completed**, 12.3 m [report](http://127.0.0.1:8000/api/v1/missions/3/report)",
        "- #2 site 1: **interrupted**"]
    assert history_markdown([], "x") == "_no missions yet_"


def test_console_draws_what_the_telemetry_says(manager) -> None:  # type: ignore[no-untyped-def]
    console = Console(manager, DEFAULT_SPEC, host="127.0.0.1", port=free_port())
    try:
        assert console.ready.wait(60.0)
        mid = manager.store.create_mission(1, {})
        manager.store.finish_mission(mid, "completed", "", {"distance_m": 3.0}, [], [],
                                     {"status": "completed"})
        manager._last_mission_id = mid
        manager._on_live(_tel(1.0, 2.0))
        console.sync()
        manager._on_live(_tel(5.0, 3.0, failures=1, recoveries=1))
        console.sync()
        assert [m.kind for m in console.overlays.markers] == ["disengagement", "recovery"]
        assert console.overlays._keep_out_nodes == []
        tel = _tel(6.0, 3.2, failures=1, recoveries=1,
                   keep_outs=[KeepOut(3.0, 2.0, 0.4, 0.5, "hub_snag")])
        manager._on_live(tel)
        console.sync()
        assert console.overlays._keep_outs == [(3.0, 2.0, 0.4)]
        assert len(console.overlays._keep_out_nodes) == 2  # the disc and its label
        assert "estimate 0.50 m from truth" in console.panel.telemetry.content
        assert "energy: 1.2 kJ/m" in console.panel.telemetry.content
        assert f"#{mid} site 1: **completed**, 3.0 m [report](" in console.overlays.history.content
        from server.api.goal_list import Goal

        manager.goals.add(Goal(*_settleable_goal(manager)))
        seen: list[str] = []
        out: list[PlannedPath] = []
        worker = threading.Thread(target=lambda: out.append(manager.plan_goal_list(
            PlanOptions(planner="abitstar", plan_time_s=2.5, modes=2, stop_at_first=False))[1]))
        worker.start()
        while worker.is_alive():  # the sync thread shows the best cost while it plans
            seen.append(console.overlays.plan_summary.content)
            time.sleep(0.05)
        worker.join()
        path = out[0]
        assert any(c.startswith("planning... leg 1: best cost") for c in seen), set(seen)
        version, planning, points = manager.plan_progress()
        assert not planning and points and [p.leg for p in points] == [0] * len(points)
        costs = [p.cost for p in points]
        assert costs == sorted(costs, reverse=True)  # each point improves on the last
        console.sync()
        assert console.overlays.plan_summary.content.startswith(f"**{path.status}**")
        t, c = console.overlays.cost_plot.data[:2]
        assert len(t) >= 2 and c[-1] == pytest.approx(path.history[-1][1])
    finally:
        console.stop()


def test_cost_steps_and_rounded_summary() -> None:
    hist = [(0.0146, 30.0), (1.5, 24.0)]
    t, c = cost_steps(hist, 3.0)
    assert t.tolist() == [0.0146, 1.5, 1.5, 3.0] and c.tolist() == [30.0, 30.0, 24.0, 24.0]
    assert cost_steps([], 3.0) is None
    plan = PlannedPath([], "exact", "abitstar", 24.0, 12.345, 0.01463807, 3.0, {}, hist)
    assert plan_summary(plan) == ("**exact**: 12.3 m, cost 24.0, first solution 0.01 s, "
                                  "2 improvements")


def test_progress_line_while_planning() -> None:
    class _Md:
        content = ""

    class _Plot:
        data: object = None

    from server.console._overlays import Overlays

    o = Overlays.__new__(Overlays)
    o.plan_summary, o.cost_plot = _Md(), _Plot()  # type: ignore[assignment]
    o.show_progress(True, [])
    assert o.plan_summary.content == "planning... no solution yet"
    o.show_progress(True, [PlanProgress(leg=0, cost=20.0, t_s=0.2),
                           PlanProgress(leg=0, cost=12.34, t_s=0.51)])
    assert o.plan_summary.content == "planning... leg 1: best cost 12.3 after 0.5 s"
    assert o.cost_plot.data[1].tolist() == [20.0, 20.0, 12.34]  # type: ignore[index]
