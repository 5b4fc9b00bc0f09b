"""RecoveryEpisode alone: the event's kind and wheel, the stop clock, the keep-out, the back-off."""

from dataclasses import dataclass

import numpy as np
import pytest

from server.autonomy.failure_types import FailureEvent, FailureKind
from server.autonomy.recovery import RecoveryParams, keep_out_at_wheel
from server.autonomy.recovery_episode import (
    RECOVERABLE,
    SNAG_KINDS,
    RecoveryEpisode,
    event_kind,
)
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.transforms import Pose

RP = RecoveryParams()


def episode(wheel: int = 0) -> RecoveryEpisode:
    ev = FailureEvent(FailureKind.HUB_SNAG, 12.0, 3.0, 0.0, "snag", wheel=wheel)
    track = np.column_stack([np.arange(0.0, 3.0, 0.25), np.zeros(12)])  # x = 0 .. 2.75 m
    return RecoveryEpisode(ev, Pose(3.0, 0.0, 0.75), 0.1, 0.0, track, stop_t0_s=12.0)


def test_kinds_and_the_event_as_any_object() -> None:
    assert {"hub_snag", "overhang_stuck", "no_progress", "limb_saturation"} == SNAG_KINDS
    assert SNAG_KINDS | {"collapse"} == RECOVERABLE  # overheating and tip-over end a trial
    ep = episode(wheel=2)
    assert ep.kind == "hub_snag" and ep.wheel == 2

    @dataclass
    class Plain:  # a monitor may report any object with a kind (a str here) and no wheel
        kind: str

    assert event_kind(Plain("collapse")) == "collapse"
    assert RecoveryEpisode(Plain("collapse"), Pose(0, 0, 0), 0, 0, np.zeros((0, 2)), 0).wheel == -1


def test_stop_clock_and_the_keep_out_at_the_wheel() -> None:
    ep = episode(wheel=0)
    assert not ep.stop_over(12.0 + RP.stop_s - 0.05, RP) and ep.stop_over(12.0 + RP.stop_s, RP)
    ep.stop_t0_s += 5.0  # a thermal hold of 5 s moves the clock on
    assert not ep.stop_over(12.0 + RP.stop_s, RP)
    k = ep.mark_spot(SPEC, RP, [])
    assert k == keep_out_at_wheel(SPEC, RP, ep.pose, 0, 0.1, 0.0, 0.75 + RP.keep_out_height_m,
                                  "hub_snag")
    assert k.kind == "hub_snag" and k.x > 3.0 + SPEC.footprint_array[0, 0]  # ahead of wheel 1
    assert ep.take_keep_out() is k and ep.take_keep_out() is None  # placed once


def test_back_away_reverses_along_the_track_not_yet_backed_along() -> None:
    ep = episode()
    first = ep.back_away(Pose(3.0, 0.0, 0.75), 13.0, RP, 0.2, 1.2)
    assert ep.backaway is first and first.distance_m == 1.2
    assert first.path_xy[0] == pytest.approx([3.0, 0.0])
    assert first.path_xy[-1] == pytest.approx([1.8, 0.0])
    # A further back-off from 2.0 m: the track points nearer the event than the rover
    # (x > 2.0) are dropped, so it reverses on from where it stands.
    again = ep.back_away(Pose(2.0, 0.0, 0.75), 40.0, RP, 0.2, RP.backoff_m)
    assert ep.backaway is again and again.path_xy[0] == pytest.approx([2.0, 0.0])
    assert np.all(np.diff(again.path_xy[:, 0]) < 0) and again.path_xy[-1] == pytest.approx([0.8, 0.0])
