"""The thermal hold (server/autonomy/thermal_hold.py) and the navigator's "cool" phase."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.recovery import RecoveryParams
from server.autonomy.rover_io import SensorFrame
from server.autonomy.thermal_hold import ThermalHold, ThermalHoldParams
from tests.autonomy.test_navigator import UnicycleRover, make, run, straight_plan

LIMIT_C = 130.0


def _temps(c: float) -> np.ndarray:
    return np.full((4, 5), 35.0) + np.eye(4, 5) * (c - 35.0)  # one winding hot


def test_holds_past_the_hold_temperature_and_goes_on_below_resume() -> None:
    hold = ThermalHold(LIMIT_C, ThermalHoldParams(hold_margin_c=15.0, resume_margin_c=35.0))
    assert hold.update(_temps(110.0), 0.0) == (False, "")
    assert hold.update(_temps(115.0), 1.0) == (True, "start")
    assert hold.update(_temps(100.0), 2.0) == (True, "")  # not cool yet (resume at 95 C)
    assert hold.update(_temps(94.0), 30.0) == (False, "end")
    assert hold.holds == 1 and hold.held_s == pytest.approx(29.0)


def test_a_hold_that_does_not_cool_times_out_and_rearms_only_after_cooling() -> None:
    hold = ThermalHold(LIMIT_C, ThermalHoldParams(max_hold_s=10.0))
    assert hold.update(_temps(120.0), 0.0) == (True, "start")
    assert hold.update(_temps(120.0), 10.0) == (False, "end")
    assert hold.update(_temps(125.0), 11.0) == (False, "")  # not re-armed: still hot
    assert hold.update(_temps(90.0), 12.0) == (False, "")
    assert hold.update(_temps(118.0), 13.0) == (True, "start")
    assert hold.holds == 2


def test_disabled_never_holds() -> None:
    hold = ThermalHold(LIMIT_C, ThermalHoldParams(enabled=False))
    assert hold.update(_temps(129.0), 0.0) == (False, "")


@pytest.mark.parametrize("kw", [{"hold_margin_c": 0.0}, {"hold_margin_c": 40.0},
                                {"max_hold_s": 0.0}, {"max_hold_s": math.inf}])
def test_bad_parameters_are_refused(kw) -> None:
    with pytest.raises(InvalidInput, match="ThermalHoldParams"):
        ThermalHold(LIMIT_C, ThermalHoldParams(**kw))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(20.0, 140.0), min_size=1, max_size=60))
def test_holding_always_starts_hot_and_ends_cool_or_late(temps) -> None:
    p = ThermalHoldParams(max_hold_s=5.0)
    hold = ThermalHold(LIMIT_C, p)
    for k, c in enumerate(temps):
        was = hold.holding
        since = hold.since_s
        holding, change = hold.update(_temps(c), float(k))
        if change == "start":
            assert not was and c >= LIMIT_C - p.hold_margin_c
        if change == "end":
            assert was and (c < LIMIT_C - p.resume_margin_c or k - since >= p.max_hold_s)
        assert holding == hold.holding


class HotRover(UnicycleRover):
    """Moving inside a hot zone heats a winding 4 C/s; it cools towards 35 C otherwise."""

    def __init__(self, hot_zone, snag_zones=()):
        super().__init__(snag_zones=snag_zones)
        self.hot_zone = hot_zone
        self.temp_c = 35.0
        self.peak_c = 35.0

    def read(self) -> SensorFrame:
        return SensorFrame(t_s=self.t, winding_temps_c=_temps(self.temp_c))

    def step(self, dt: float) -> None:
        zx, zy, r = self.hot_zone
        moving = self.vx != 0.0 or self.wz != 0.0
        if moving and math.hypot(self.x - zx, self.y - zy) < r:
            self.temp_c += 4.0 * dt
        else:
            self.temp_c += (35.0 - self.temp_c) * dt / 30.0
        self.peak_c = max(self.peak_c, self.temp_c)
        super().step(dt)


def test_the_navigator_stands_to_cool_then_replans_and_completes() -> None:
    rover = HotRover(hot_zone=(0.0, 0.0, 20.0))  # the whole drive heats: 10 m at 0.1 m/s
    plan, calls = straight_plan()
    nav = make(rover, plan, goals=[(10.0, 0.0)])
    ticks = run(nav, t_max=3000.0)
    assert nav.status == "completed", nav.message
    assert nav.thermal.holds >= 1 and rover.peak_c < LIMIT_C
    cool = [t for t in ticks if t.phase == "cool"]
    assert cool
    # The rover stands while it cools: no pose change across any tick of a hold.
    for a, b in zip(ticks[:-1], ticks[1:], strict=True):
        if a.phase == "cool" and b.phase == "cool":
            assert (b.estimate.x, b.estimate.y, b.estimate.yaw) == (a.estimate.x, a.estimate.y,
                                                                   a.estimate.yaw)
    assert len(calls) == 1 + nav.thermal.holds  # each hold ends in a re-plan from there
    assert nav.recoveries == 0 and not nav.events


def test_without_recovery_there_is_no_hold() -> None:
    rover = HotRover(hot_zone=(0.0, 0.0, 20.0))
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(10.0, 0.0)], recovery=RecoveryParams(enabled=False))
    ticks = run(nav, t_max=3000.0)
    assert nav.status == "completed"  # this fake has no overheating check
    assert nav.thermal.holds == 0 and "cool" not in {t.phase for t in ticks}
    assert rover.peak_c > LIMIT_C


def test_a_hold_while_backing_off_goes_on_backing_afterwards_and_completes() -> None:
    # Snag at x = 3 m; moving near it heats a winding, so the back-off itself runs hot.
    rover = HotRover(hot_zone=(3.0, 0.0, 2.5), snag_zones=[(3.0, 0.0, 0.3)])
    rover.temp_c = 100.0  # already warm when the snag comes
    plan, _ = straight_plan()
    nav = make(rover, plan, goals=[(6.0, 0.0)])
    ticks = run(nav, t_max=3000.0)
    assert nav.status == "completed", nav.message
    assert nav.recoveries == 1 and rover.peak_c < LIMIT_C
    phases = [t.phase for t in ticks]
    backing_then_cool = [i for i in range(1, len(phases))
                         if phases[i - 1] == "backing" and phases[i] == "cool"]
    assert backing_then_cool, "the hold should start during the back-off"
    i = backing_then_cool[0]
    j = i + phases[i:].index(next(p for p in phases[i:] if p != "cool"))
    assert phases[j] == "backing"  # the back-off goes on after the hold...
    held_s = ticks[j].t_s - ticks[i].t_s
    assert held_s > 5.0
    # ...and the hold's time did not count against the back-off's timeout or stall clocks.
    assert min(t.vx_mps for t in ticks[j:] if t.phase == "backing") < 0.0
