"""The planner's verdict and its reason on maps of synthetic sites with known features."""

from __future__ import annotations

import pytest

from server.autonomy.planner import motion_kernel as mk
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.autonomy.settle import Settler
from server.autonomy.settle_types import SettleReason
from server.campaign.conservatism.sampler import MotionSample
from server.campaign.conservatism.verdict import REASONS, mode_checkers, planner_verdict, reason_of
from server.sim.site_map import build_site_map
from server.sim.sites.scenarios import step_site, undercut_site


def _sample(a: tuple[float, float], b: tuple[float, float]) -> MotionSample:
    return MotionSample(0, "flat", a, b, {}, "flat")


@pytest.fixture(scope="module")
def step_checkers():  # type: ignore[no-untyped-def]
    return mode_checkers(Settler(build_site_map(step_site(0.3, size_m=8.0), seed=0).tmap, SPEC))


def test_every_kernel_code_has_a_reason() -> None:
    codes = [int(r) for r in SettleReason if r != SettleReason.OK]
    codes += [mk.F_ACTIVE_MODE, mk.F_RISE, mk.F_OVERHANG, mk.F_FACE, mk.F_HUB]
    assert {reason_of(c) for c in codes} == set(REASONS)
    with pytest.raises(KeyError, match="code 999"):
        reason_of(999)


def test_flat_ground_is_accepted_in_both_modes_at_their_cost(step_checkers) -> None:  # type: ignore[no-untyped-def]
    v = {m: planner_verdict(c, _sample((1.5, 4.0), (2.5, 4.0))) for m, c in step_checkers.items()}
    assert v["passive"].accepted and v["active"].accepted
    assert v["passive"].reason == "" and v["passive"].code == 0
    assert v["passive"].cost == pytest.approx(1.0, abs=0.01)
    assert v["active"].cost / v["passive"].cost == pytest.approx(SPEC.active_suspension_cost_weight)


def test_a_30_cm_step_is_a_face_when_active_and_needs_active_when_passive(step_checkers) -> None:  # type: ignore[no-untyped-def]
    s = _sample((2.8, 4.0), (4.1, 4.0))
    active = planner_verdict(step_checkers["active"], s)
    assert (active.accepted, active.reason, active.code) == (False, "face", mk.F_FACE)
    assert "taller than the step" in active.detail and active.pose >= 0
    passive = planner_verdict(step_checkers["passive"], s)
    assert (passive.accepted, passive.reason, passive.code) == (False, "mode", mk.F_ACTIVE_MODE)
    off = planner_verdict(step_checkers["active"], _sample((0.2, 4.0), (-0.5, 4.0)))
    assert (off.reason, off.code, off.detail) == ("settle", int(SettleReason.OUTSIDE_MAP), "pose 0: outside_map")


def test_driving_under_the_plate_is_an_overhang() -> None:
    site = undercut_site(size_m=10.0)
    checkers = mode_checkers(Settler(build_site_map(site, seed=0).tmap, SPEC))
    ex, c = site.stats["edge_x_m"], site.size_m / 2
    v = planner_verdict(checkers["active"], _sample((ex - 1.0, c), (ex + 0.2, c)))
    assert (v.accepted, v.reason, v.code) == (False, "overhang", mk.F_OVERHANG)
    assert checkers["active"].verdict((ex - 1.0, c, 0.0), (ex + 0.2, c, 0.0))[2] == v.detail


def test_the_settled_start_tilt(step_checkers) -> None:  # type: ignore[no-untyped-def]
    from server.campaign.conservatism.evaluate import settled_tilt

    settler = step_checkers["active"].settler
    roll, pitch = settled_tilt(settler, _sample((1.5, 4.0), (2.5, 4.0)))  # type: ignore[misc]
    assert abs(roll) < 0.01 and abs(pitch) < 0.01  # flat ground
    _, pitch_up = settled_tilt(settler, _sample((3.7, 4.0), (4.5, 4.0)))  # type: ignore[misc]
    assert pitch_up < -0.1  # front wheels on the 0.3 m step: nose up (negative pitch)
    assert settled_tilt(settler, _sample((0.2, 4.0), (-0.5, 4.0))) is None  # off the map
