"""Planner on real small maps: settled poses, mode rules, counters, history, planner names."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.path import Mode, PlannedPath
from server.autonomy.planner import PLANNER_NAMES, MotionChecker, Planner
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap

SPEC = DEFAULT_SPEC
START = (1.2, 1.2, 0.0)
GOAL = (8.8, 8.8)


@pytest.fixture(scope="module")
def two_mode_path(bumpy_map: TerrainMap) -> PlannedPath:
    return Planner(bumpy_map, SPEC).plan(START, [GOAL], planner="abitstar", time_s=1.5, modes=2, seed=1)


def test_every_pose_of_the_plan_settles_where_it_says(bumpy_map: TerrainMap, two_mode_path: PlannedPath) -> None:
    path = two_mode_path
    assert path.status == "exact" and path.planner == "abitstar"
    assert path.poses[0].pose.x == pytest.approx(START[0]) and path.poses[0].pose.y == pytest.approx(START[1])
    assert np.hypot(path.poses[-1].pose.x - GOAL[0], path.poses[-1].pose.y - GOAL[1]) < 1e-6
    xs = np.array([p.pose.x for p in path.poses])
    ys = np.array([p.pose.y for p in path.poses])
    yaws = np.array([p.pose.yaw for p in path.poses])
    res = Settler(bumpy_map, SPEC).settle(xs, ys, yaws)
    assert res.ok.all()
    np.testing.assert_allclose(res.contacts_world, np.stack([p.contacts_world for p in path.poses]), atol=1e-6)
    for p in path.poses:
        assert p.body_z_min_m <= p.pose.z <= p.body_z_max_m
    # Waypoints are close together (0.25 m spacing on straight segments).
    steps = np.linalg.norm(np.diff(path.positions()[:, :2], axis=0), axis=1)
    assert steps.max() <= 0.25 + 1e-6


def test_modes_follow_the_contact_spread_rule(two_mode_path: PlannedPath) -> None:
    thr = SPEC.active_suspension_threshold_m
    spreads = np.array([p.contact_spread_m for p in two_mode_path.poses])
    active = np.array([p.mode == Mode.ACTIVE for p in two_mode_path.poses])
    assert np.all(spreads[active] > thr)
    assert np.all(spreads[~active] <= thr)


def test_cost_length_counters_and_history_are_consistent(two_mode_path: PlannedPath) -> None:
    path = two_mode_path
    straight = float(np.hypot(GOAL[0] - START[0], GOAL[1] - START[1]))
    assert path.length_m >= straight - 1e-6
    assert path.cost >= path.length_m - 0.05  # weights >= 1 (waypoints are a subsample)
    assert path.first_solution_s is not None and 0 < path.first_solution_s <= path.plan_time_s
    assert path.plan_time_s == pytest.approx(1.5, abs=0.5)
    c = path.counters
    assert c["states_sampled"] > 0 and c["motions_checked"] > 0 and c["settles"] > c["motions_checked"]
    assert 0 < c["motions_to_first_solution"] < c["motions_checked"]  # it kept improving after the first
    costs = [h[1] for h in path.history]
    assert costs == sorted(costs, reverse=True)
    assert costs[-1] == pytest.approx(path.cost, rel=1e-6)


def test_one_mode_plan_has_no_active_pose(mild_map: TerrainMap) -> None:
    path = Planner(mild_map, SPEC).plan(START, [GOAL], time_s=5.0, modes=1, single_mode="passive",
                                        stop_at_first=True, seed=1)
    assert path.status == "exact"
    assert all(p.mode == Mode.PASSIVE for p in path.poses)
    assert all(p.contact_spread_m <= SPEC.active_suspension_threshold_m for p in path.poses)
    # Passive-only metres cost 1 each: the cost is the driven 3-D distance.
    assert path.cost == pytest.approx(path.length_m, rel=0.02)


def test_several_goals_are_planned_leg_by_leg(bumpy_map: TerrainMap) -> None:
    goals = [(8.5, 1.5), (8.5, 8.5, 1.57)]
    path = Planner(bumpy_map, SPEC).plan(START, goals, planner="rrtconnect", time_s=4.0, seed=2)
    assert path.status == "exact"
    d = [min(np.hypot(p.pose.x - g[0], p.pose.y - g[1]) for p in path.poses) for g in goals]
    assert max(d) < 1e-6
    assert path.poses[-1].pose.yaw == pytest.approx(1.57, abs=1e-6)


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_every_planner_name_plans_a_short_query(bumpy_map: TerrainMap, name: str) -> None:
    # The direct motion climbs a mound face above the conformable feature height, so every
    # planner must go round it (EIT* needs ~4.3 s for this seed on an idle core).
    path = Planner(bumpy_map, SPEC).plan((2.0, 5.0, 0.0), [(5.0, 5.5)], planner=name, time_s=8.0,
                                         stop_at_first=True, seed=3)
    assert path.planner == name
    assert path.status == "exact", f"{name}: {path.counters}"
    assert path.counters["motions_checked"] > 0
    assert path.first_solution_s is not None and path.plan_time_s < 8.0 + 0.5


def test_the_path_holds_its_turns_on_the_spot(bumpy_map: TerrainMap) -> None:
    # Start facing away from the goal: the path must begin with the turn the tracker drives,
    # pose by pose at the checker's angular resolution, not jump from yaw pi to the heading.
    from server.autonomy.planner.motion import MotionConfig
    from server.autonomy.transforms import wrap_angle

    res_rad = MotionConfig().angular_resolution_rad
    path = Planner(bumpy_map, SPEC).plan((1.2, 1.2, np.pi), [GOAL], planner="rrtconnect",
                                         time_s=4.0, seed=5)
    assert path.status == "exact"  # a yaw of exactly +pi once failed at once in OMPL
    xy = path.positions()[:, :2]
    yaws = np.array([p.pose.yaw for p in path.poses])
    at_start = np.linalg.norm(xy - xy[0], axis=1) < 1e-9
    first_move = int(np.argmin(at_start))
    assert first_move >= 3  # a ~3 rad turn at the start, several poses
    heading = np.arctan2(*(xy[first_move] - xy[0])[::-1])
    assert abs(wrap_angle(yaws[first_move - 1] - heading)) < 1e-6
    # Everywhere: consecutive poses at one spot differ by at most one angular step.
    same = np.linalg.norm(np.diff(xy, axis=0), axis=1) < 1e-9
    dyaw = np.abs(wrap_angle(np.diff(yaws)))
    assert np.all(dyaw[same] <= res_rad + 1e-6)


def test_warm_start_is_rechecked_and_never_made_worse(mild_map: TerrainMap) -> None:
    planner = Planner(mild_map, SPEC)
    start, goal = (2.0, 5.0, 0.0), (8.0, 5.5, 0.0)
    first = planner.plan(start, [goal], time_s=2.0, modes=2, stop_at_first=True, seed=3)
    assert first.status == "exact"
    again = planner.plan(start, [goal], time_s=1.0, modes=2, seed=4, warm_start=first)
    assert again.status == "exact" and again.first_solution_s == 0.0
    assert again.cost <= first.history[0][1] + 1e-9
    costs = [c for _, c in again.history]
    assert costs == sorted(costs, reverse=True)
    with pytest.raises(InvalidInput, match="warm_start"):
        planner.plan(start, [goal], time_s=0.5, warm_start=[(3.0, 3.0, 0.0), (8.0, 5.5, 0.0)])
    with pytest.raises(InvalidInput, match="one goal"):
        planner.plan(start, [goal, (8.0, 8.0)], time_s=0.5, warm_start=first)


def test_a_warm_start_that_does_not_check_is_ignored() -> None:
    from tests.autonomy.planner.maps import RES, bumpy_heights

    domes = TerrainMap.from_heightfield(bumpy_heights(10.0, seed=5, count=10), RES)  # walls
    planner = Planner(domes, SPEC)
    start, goal = (2.0, 5.0, 0.0), (8.0, 5.5, 0.0)
    # Through a place where the rover cannot settle: not a drivable chain of motions.
    gx, gy = (a.ravel() for a in np.meshgrid(np.arange(3.0, 7.0, 0.1), np.arange(3.0, 7.0, 0.1)))
    res = planner.settler.settle(gx, gy, np.zeros(gx.size))
    k = int(np.flatnonzero(~res.ok)[0])
    bad = [start, (float(gx[k]), float(gy[k]), 0.0), goal]
    checker = MotionChecker(planner.settler, 2, planner.motion_config)
    assert not all(checker.evaluate(a, b)[0] for a, b in zip(bad[:-1], bad[1:], strict=True))
    path = planner.plan(start, [goal], time_s=1.5, modes=2, seed=5, warm_start=bad)
    assert path.status == "exact" and path.first_solution_s is not None and path.first_solution_s > 0.0


def test_a_motion_budget_plans_the_same_path_whatever_the_wall_clock(bumpy_map: TerrainMap) -> None:
    # The whole budget is used (no stop at the first solution): with a budget in seconds
    # the path depends on how fast the machine is; in motion checks it does not.
    def run(time_s: float) -> PlannedPath:
        return Planner(bumpy_map, SPEC).plan(START, [GOAL], planner="abitstar", time_s=time_s,
                                             seed=7, max_motions=150)

    a, b = run(30.0), run(60.0)
    assert a.status == b.status == "exact"
    assert a.plan_time_s < 30.0  # the budget ended it, not the clock
    assert 150 <= a.counters["motions_checked"] < 150 + 50
    assert [p.pose for p in a.poses] == [p.pose for p in b.poses]
    assert a.cost == b.cost


def test_a_bad_motion_budget_is_refused(bumpy_map: TerrainMap) -> None:
    with pytest.raises(InvalidInput, match="max_motions"):
        Planner(bumpy_map, SPEC).plan(START, [GOAL], max_motions=0)


def test_planner_settings_reach_ompl_and_unknown_ones_are_refused(mild_map: TerrainMap) -> None:
    start, goal = (2.0, 2.0, 0.0), (4.0, 2.5)
    tuned = Planner(mild_map, planner_settings={"abitstar": {"SamplesPerBatch": 20}})
    path = tuned.plan(start, [goal], time_s=2.0, stop_at_first=True, seed=1)
    assert path.status == "exact"
    bad = Planner(mild_map, planner_settings={"abitstar": {"NoSuchSetting": 1}})
    with pytest.raises(InvalidInput, match="NoSuchSetting"):
        bad.plan(start, [goal], time_s=1.0, seed=1)


def test_on_progress_reports_each_improvement_while_it_plans(bumpy_map: TerrainMap) -> None:
    planner = Planner(bumpy_map, SPEC)
    seen: list[tuple[int, float]] = []
    planner.on_progress = lambda leg, cost: seen.append((leg, cost))
    path = planner.plan(START, [GOAL], planner="abitstar", time_s=1.5, modes=2, seed=1)
    assert seen and {leg for leg, _ in seen} == {0}
    assert [c for _, c in seen] == [c for _, c in path.history]  # the same improvements
