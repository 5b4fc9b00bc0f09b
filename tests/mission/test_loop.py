"""One short real mission: generated site, cached global map, SimRover, truth localizer,
OMPL planner, tracker, mobility controller and failure monitor, with an MCAP log."""

from __future__ import annotations

import json
import math
import threading

import pytest

from server.autonomy.navigator import TICK_STATES
from server.mission import MissionConfig, MissionControl, run_mission
from server.mission.run_log import read_run_log
from server.sim.mission_world import open_sim_world

SITE, SEED, SIZE = 1, 0, 12.0


def _goal_ahead(dist_m: float) -> tuple[float, float]:
    from server.sim.sites import generate_site

    site = generate_site(SITE, SEED, SIZE)
    assert site.mission is not None
    sx, sy, _ = site.mission.start
    gx, gy = site.mission.goals[0]
    b = math.atan2(gy - sy, gx - sx)
    return sx + dist_m * math.cos(b), sy + dist_m * math.sin(b)


@pytest.fixture(scope="module")
def mission(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("mission")
    cfg = MissionConfig(site_id=SITE, seed=SEED, size_m=SIZE, goals=[_goal_ahead(2.0)],
                        localizer="truth", plan_time_s=2.0, max_sim_s=120.0, out_dir=out)
    tele, plans = [], []
    res = run_mission(cfg, open_sim_world, on_telemetry=tele.append, on_plan=plans.append)
    return cfg, res, tele, plans


def test_short_mission_completes_with_metrics(mission) -> None:
    cfg, res, tele, plans = mission
    assert res.status == "completed", res.message
    m = res.metrics
    assert 1.5 <= m["distance_m"] <= 3.0  # 2 m goal, stopped 0.20 m short (the arrival radius)
    assert m["failures"] == 0 and m["raw_events"] == 0 and res.failure_class is None
    assert m["rmse_wheel_contact_m"] is not None and m["rmse_wheel_contact_m"] <= 0.11
    assert m["energy_kj_per_m"] > 0 and m["hotel_kj"] > 0
    assert m["time_to_goal_s"] is not None and m["time_to_goal_s"] >= m["distance_m"] / 0.2
    assert len(res.plans) >= 1 and res.plans[0].status == "exact"
    g = cfg.goals[0]
    end = res.track[-1]
    # completed on the truth: the true pose ended within the goal tolerance
    assert math.hypot(end.x - g[0], end.y - g[1]) <= m["goal_tolerance_m"] == 0.35
    assert m["goal_error_truth_m"] == pytest.approx(math.hypot(end.x - g[0], end.y - g[1]))
    assert m["reached_by_truth"] == 1 and m["completed_by_estimate"] is True
    # truth localizer: its estimate is the truth of the tick before (~1 mm behind)
    assert m["estimate_error_at_goal_m"] == pytest.approx(0.0, abs=0.01)
    # the traverse RMSE covers every tick since the first plan (the stops too)
    assert m["rmse_wheel_contact_tracking_m"] == m["rmse_wheel_contact_m"]
    assert 0.0 < m["rmse_wheel_contact_traverse_m"] <= 0.11
    # Telemetry ~2 Hz of sim time; each plan is its own message, sent once when made.
    assert len(tele) >= m["loop_sim_s"] / 0.5 - 2
    assert [p.path for p in plans] == res.plans and plans[0].event.reason == "start"
    assert [p.event for p in plans] == res.plan_events and not plans[0].event.replan
    assert plans[0].event.t_s == tele[0].t_s and plans[0].event.goal_index == 0
    assert {t.tracker_state for t in tele} & {"steer", "drive"}
    assert {t.tracker_state for t in tele} <= set(TICK_STATES)


def test_run_log_and_summary(mission) -> None:
    cfg, res, _, _ = mission
    summary = json.loads((cfg.out_dir / "summary.json").read_text())
    for k in ("status", "distance_m", "rot_distance_m", "rmse_wheel_contact_m", "failures",
              "recoveries", "energy_kj_per_m", "wall_s"):
        assert k in summary
    assert summary["distance_m"] == pytest.approx(res.metrics["distance_m"])
    log = read_run_log(res.log_path)
    assert len(log["/rover/truth"]) == len(log["/telemetry"]) >= 5
    assert len(log["/plan"]) == len(res.plans) and "/lidar" in log


def test_cancel_from_another_thread_stops_the_rover(tmp_path) -> None:
    control = MissionControl()
    seen = []

    def on_tele(t) -> None:
        seen.append(t)
        if len(seen) == 6:
            threading.Thread(target=control.cancel).start()

    cfg = MissionConfig(site_id=SITE, seed=SEED, size_m=SIZE, goals=[_goal_ahead(2.0)],
                        localizer="truth", plan_time_s=2.0, max_sim_s=120.0)
    res = run_mission(cfg, open_sim_world, control, on_telemetry=on_tele)
    assert res.status == "cancelled" and res.metrics["failures"] == 0
    assert res.metrics["distance_m"] < 1.5


def test_the_plan_function_budgets_motion_checks_not_seconds() -> None:
    from server.autonomy.rover_spec import DEFAULT_SPEC
    from server.autonomy.terrain_map import TerrainMap
    from server.mission import MOTIONS_PER_PLAN_S, make_plan_fn
    from tests.autonomy.planner.maps import RES, bumpy_heights

    tmap = TerrainMap.from_heightfield(bumpy_heights(10.0, seed=4, count=25, smooth=True), RES)
    budget_s = 0.5
    paths = []
    for _ in range(2):
        plan = make_plan_fn(DEFAULT_SPEC, MissionConfig(site_id=1, seed=3, plan_time_s=budget_s,
                                                        plan_stop_at_first=False))
        paths.append(plan(tmap, (1.2, 1.2, 0.0), (8.8, 8.8), ()))
    a, b = paths
    want = budget_s * MOTIONS_PER_PLAN_S
    assert a.status == "exact" and want <= a.counters["motions_checked"] < want + 50
    assert [p.pose for p in a.poses] == [p.pose for p in b.poses]
    timed = make_plan_fn(DEFAULT_SPEC, MissionConfig(site_id=1, seed=3, plan_time_s=budget_s,
                                                     plan_stop_at_first=False, plan_budget="time"))
    assert timed(tmap, (1.2, 1.2, 0.0), (8.8, 8.8), ()).plan_time_s >= budget_s
