"""The Navigator's planning step alone: plan_leg's acceptance, keep-outs and errors, and the
off-path trigger."""

from __future__ import annotations

import math

import numpy as np

from server.autonomy.errors import PlanningFailed
from server.autonomy.ground_below_wheels import planned_contact_z
from server.autonomy.leg_planning import ReplanWatch, plan_leg, planning_map
from server.autonomy.navigator_types import NavigatorParams
from server.autonomy.path import Mode, PathPose, PlannedPath
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.transforms import Pose


def _path(status: str, xs: list[float], plan_time_s: float = 0.5) -> PlannedPath:
    poses = [PathPose(Pose(x, 0.0, 0.7), Mode.ACTIVE, 0.5, 0.9, np.full((4, 3), x))
             for x in xs]
    return PlannedPath(poses, status, "abitstar", 1.0, 1.0, 0.1, plan_time_s)


def test_plan_leg_keeps_an_exact_path_and_counts_planning_time() -> None:
    seen = []

    def plan_fn(tmap, start, goal, keep_outs):  # type: ignore[no-untyped-def]
        seen.append((start, goal, keep_outs))
        return _path("exact", [0.0, 1.0, 2.0], plan_time_s=0.7)

    far = KeepOut(5.0, 0.0, 0.4, 1.0, "hub_snag")
    under = KeepOut(0.0, 0.0, 0.4, 1.0, "hub_snag")  # under the rover: dropped
    leg = plan_leg(plan_fn, "map", Pose(0.0, 0.0, 0.7), (2.0, 0.0), [far, under],
                   NavigatorParams(), DEFAULT_SPEC)
    assert leg.path is not None and leg.message == "" and leg.plan_wall_s == 0.7
    start, goal, keep_outs = seen[0]
    assert start == (0.0, 0.0, 0.0) and goal == (2.0, 0.0) and keep_outs == (far,)


def test_plan_leg_says_why_there_is_no_path() -> None:
    def approximate(tmap, start, goal, keep_outs):  # type: ignore[no-untyped-def]
        return _path("approximate", [0.0, 1.0], plan_time_s=0.4)

    leg = plan_leg(approximate, None, Pose(0.0, 0.0, 0.7), (2.0, 0.0), [], NavigatorParams(),
                   DEFAULT_SPEC)
    assert leg.path is None and leg.plan_wall_s == 0.4
    assert leg.message == "planner returned status 'approximate' to (2.0, 0.0)"

    def fails(tmap, start, goal, keep_outs):  # type: ignore[no-untyped-def]
        raise PlanningFailed("no path within the budget")

    leg = plan_leg(fails, None, Pose(0.0, 0.0, 0.7), (2.0, 0.0), [], NavigatorParams(),
                   DEFAULT_SPEC)
    assert leg.path is None and leg.plan_wall_s == 0.0
    assert leg.message == "PlanningFailed: no path within the budget"


def test_planning_map_is_the_global_one_or_waits_for_a_local_one() -> None:
    class NoLocalYet:
        def local_map(self) -> None:
            return None

    pose = Pose(0.0, 0.0, 0.7)
    assert planning_map(NavigatorParams(), "global", NoLocalYet(), pose, DEFAULT_SPEC) == "global"
    local = NavigatorParams(map_kind="local")
    assert planning_map(local, "global", NoLocalYet(), pose, DEFAULT_SPEC) is None


def test_off_path_counts_from_the_closest_approach() -> None:
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    watch = ReplanWatch()
    # starting 0.8 m off the path (it starts away from R) is no deviation yet
    assert not watch.off_path(xy, Pose(1.0, 0.8, 0.7), allowance_m=0.5)
    assert watch.path_approach_m == 0.8
    assert not watch.off_path(xy, Pose(1.0, 0.1, 0.7), allowance_m=0.5)
    assert not watch.off_path(xy, Pose(1.0, 0.55, 0.7), allowance_m=0.5)
    assert watch.off_path(xy, Pose(1.0, 0.65, 0.7), allowance_m=0.5)
    assert math.isclose(watch.path_approach_m, 0.1)


def test_planned_contacts_at_the_nearest_pose() -> None:
    path = _path("exact", [0.0, 1.0, 2.0])
    z = planned_contact_z(path, np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
                          Pose(1.2, 0.1, 0.7))
    assert z.tolist() == [1.0, 1.0, 1.0, 1.0]
