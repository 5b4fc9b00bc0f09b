"""The Navigator executes an approved plan: it tracks that path from the first tick, plans
only when it leaves it (failure, deviation), and names the reason of every plan."""

from __future__ import annotations

import math

import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.navigator import Navigator, NavigatorParams, PlanReason
from server.autonomy.path import PlannedPath
from tests.autonomy.test_navigator import (
    DEFAULT_SPEC,
    Monitor,
    Truth,
    TwistMobility,
    UnicycleRover,
    make,
    run,
    straight_plan,
)

GOALS = [(3.0, 0.0), (3.0, 2.0)]


def approved_path() -> PlannedPath:
    """One exact path start -> goal 1 -> goal 2 (what POST /plans returns for two goals)."""
    plan, _ = straight_plan()
    a = plan(None, (0.0, 0.0, 0.0), GOALS[0], ())
    b = plan(None, (*GOALS[0], 0.0), GOALS[1], ())
    return PlannedPath(a.poses + b.poses[1:], "exact", "approved", 5.0, 5.0, 0.1, 0.7)


def test_the_approved_path_is_tracked_through_every_goal_without_planning() -> None:
    rover = UnicycleRover()
    plan, calls = straight_plan()
    path = approved_path()
    nav = Navigator(
        DEFAULT_SPEC, rover, Truth(rover), plan, TwistMobility(), GOALS, global_map=object(),
        failure_monitor=Monitor(rover), params=NavigatorParams(), approved_plan=path)
    ticks = run(nav)
    assert nav.status == "completed", nav.message
    assert calls == [] and nav.plans == [path]  # no plan made: the approved one ran
    assert ticks[0].new_plan is path and ticks[0].plan_reason is PlanReason.APPROVED
    assert all(t.new_plan is None for t in ticks[1:])
    assert [t.goal_index for t in ticks] == sorted(t.goal_index for t in ticks)
    assert math.hypot(rover.x - 3.0, rover.y - 2.0) <= 0.35
    assert nav.plan_wall_s == pytest.approx(0.7)  # the approved plan's planning time


def test_a_snag_on_the_approved_path_replans_for_recovery_then_plans_the_next_goal() -> None:
    rover = UnicycleRover(snag_zones=[(1.5, 0.0, 0.3)])
    plan, calls = straight_plan()
    nav = Navigator(DEFAULT_SPEC, rover, Truth(rover), plan, TwistMobility(), GOALS,
                    global_map=object(), failure_monitor=Monitor(rover),
                    approved_plan=approved_path())
    ticks = run(nav)
    assert nav.status == "completed", nav.message
    reasons = [t.plan_reason for t in ticks if t.new_plan is not None]
    assert reasons == [PlanReason.APPROVED, PlanReason.RECOVERY, PlanReason.NEXT_GOAL]
    assert len(calls) == 2 and len(nav.plans) == 3


def test_leaving_the_approved_path_replans_off_path() -> None:
    rover = UnicycleRover()
    plan, calls = straight_plan()
    nav = Navigator(DEFAULT_SPEC, rover, Truth(rover), plan, TwistMobility(), GOALS,
                    global_map=object(), failure_monitor=Monitor(rover),
                    params=NavigatorParams(off_path_replan_m=1.0), approved_plan=approved_path())
    for _ in range(100):
        nav.step()
    assert calls == [] and nav.status is None
    rover.y -= 1.5
    ticks = [nav.step() for _ in range(3)]
    assert len(calls) == 1
    assert [t.plan_reason for t in ticks if t.new_plan is not None] == [PlanReason.OFF_PATH]


def test_without_an_approved_plan_every_plan_names_its_reason() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    ticks = run(make(rover, plan, goals=GOALS))
    reasons = [t.plan_reason for t in ticks if t.new_plan is not None]
    assert reasons == [PlanReason.START, PlanReason.NEXT_GOAL]
    assert all(t.plan_reason is None for t in ticks if t.new_plan is None)


def test_an_unusable_approved_plan_is_refused_with_the_reason() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    good = approved_path()

    def nav(path: PlannedPath, **kw) -> Navigator:
        return Navigator(DEFAULT_SPEC, rover, Truth(rover), plan, TwistMobility(), GOALS,
                         global_map=object(), params=NavigatorParams(**kw), approved_plan=path)

    with pytest.raises(InvalidInput, match="global map only"):
        nav(good, map_kind="local")
    with pytest.raises(InvalidInput, match="exact"):
        nav(PlannedPath(good.poses, "approximate", "x", 1.0, 1.0, None, 0.1))
    short = PlannedPath(good.poses[: len(good.poses) // 3], "exact", "x", 1.0, 1.0, 0.1, 0.1)
    with pytest.raises(InvalidInput, match="not at the last goal"):
        nav(short)
