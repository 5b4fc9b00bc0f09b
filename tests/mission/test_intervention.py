"""The field team's intervention, simulated: recovery OFF goes on past a failure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.autonomy.recovery import RecoveryParams
from server.mission.intervention import (
    MAX_INTERVENTIONS,
    OPERATOR_TIME_S,
    Operator,
    OperatorReset,
    can_intervene,
    set_down_pose,
    straight_set_down,
)
from tests.autonomy.test_navigator import UnicycleRover, make, run, straight_plan

PATH = [(0.25 * k, 0.0, 0.0) for k in range(41)]  # x 0..10 m along y = 0


def test_the_rover_is_set_down_on_its_path_past_the_failure() -> None:
    assert set_down_pose(PATH, (3.1, 0.2), (10.0, 0.0)) == (4.0, 0.0, 0.0)  # 3.0 + 1 m
    assert set_down_pose(PATH, (3.1, 0.2), (10.0, 0.0), skip_m=2.0) == (5.0, 0.0, 0.0)
    # never onto the goal: 1 m clear of it, however close the failure was
    x, _, _ = set_down_pose(PATH, (8.6, 0.0), (10.0, 0.0))  # type: ignore[misc]
    assert x == pytest.approx(9.0)
    assert set_down_pose(PATH, (9.6, 0.0), (10.0, 0.0))[0] == pytest.approx(9.5)  # type: ignore[index]
    assert set_down_pose([], (0.0, 0.0), (1.0, 1.0)) is None
    sx, sy, yaw = straight_set_down((0.0, 0.0), (0.0, 5.0))
    assert (sx, sy, yaw) == pytest.approx((0.0, 1.0, math.pi / 2))
    assert straight_set_down((0.0, 0.0), (0.0, 1.5))[1] == pytest.approx(0.5)


def test_which_failures_an_operator_clears() -> None:
    assert can_intervene("hub_snag", 0, 10.0, 600.0)
    assert can_intervene("localization_lost", 0, 10.0, 600.0)
    assert not can_intervene("planning", 0, 10.0, 600.0)  # no path: lifting does not help
    assert not can_intervene("timeout", 0, 10.0, 600.0)
    assert not can_intervene("hub_snag", MAX_INTERVENTIONS, 10.0, 600.0)
    assert not can_intervene("hub_snag", 0, 600.0 - OPERATOR_TIME_S, 600.0)  # no time left


class World:
    """The unicycle rover's world, with the operator's hook."""

    def __init__(self, rover: UnicycleRover) -> None:
        self.rover = rover
        self.resets: list[tuple[float, float, float]] = []

    def operator_reset(self, x: float, y: float, yaw: float) -> None:
        self.rover.x, self.rover.y, self.rover.yaw = x, y, yaw
        self.resets.append((x, y, yaw))

    def truth(self):  # noqa: ANN201
        return type("T", (), {"world_from_rover": self.rover.pose()})()


class Record:
    def __init__(self) -> None:
        self.breaks = 0

    def break_track(self) -> None:
        self.breaks += 1


def _drive(snags: list[tuple[float, float, float]], goal: tuple[float, float], max_sim_s: float):
    rover = UnicycleRover(snag_zones=snags)
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[goal], recovery=RecoveryParams(enabled=False))
    world, rec = World(rover), Record()
    assert isinstance(world, OperatorReset)
    op = Operator(world, None, max_sim_s)
    while True:
        run(nav, t_max=max_sim_s)
        if not op.maybe_intervene(nav, rec, rover.pose(), rover.t):
            return nav, op, world, rec, rover


def test_recovery_off_goes_on_past_each_failure_to_its_goal() -> None:
    nav, op, world, rec, rover = _drive([(3.0, 0.0, 0.3), (6.0, 0.0, 0.3)], (9.0, 0.0), 600.0)
    assert nav.status == "completed", nav.message
    assert math.hypot(rover.x - 9.0, rover.y) <= 0.35
    assert nav.failures == 2 and len(op.done) == 2 and rec.breaks == 2  # two disengagements
    assert [i.kind for i in op.done] == ["hub_snag", "hub_snag"]
    # set down past each snag zone, on the path (y = 0), ahead of where it stuck
    for i, (x, y, _) in zip(op.done, world.resets, strict=True):
        assert y == pytest.approx(0.0, abs=1e-6) and x >= i.x + 0.9
    s = op.summary()
    assert s["interventions"] == 2 and s["intervention_time_s"] == 2 * OPERATOR_TIME_S
    assert [e["kind"] for e in s["intervention_events"]] == ["hub_snag", "hub_snag"]


def test_without_time_left_the_failure_ends_the_trial() -> None:
    nav, op, world, _, _ = _drive([(3.0, 0.0, 0.3)], (9.0, 0.0), 40.0 + OPERATOR_TIME_S * 0.5)
    assert nav.status == "failed" and nav.failure_class == "hub_snag" and not op.done
    assert world.resets == []


def test_resume_only_after_a_failure_and_keeps_the_counts() -> None:
    rover = UnicycleRover()
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(2.0, 0.0)])
    nav.resume()  # running: no effect
    assert nav.status is None
    run(nav)
    nav.resume()  # completed: no effect
    assert nav.status == "completed"
    assert np.isfinite(rover.x)
