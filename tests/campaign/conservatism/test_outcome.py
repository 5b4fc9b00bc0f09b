"""The physics outcome classifier on constructed runs: each class, and the worst-first order."""

from __future__ import annotations

import math
from typing import Any

import pytest

from server.autonomy.rover_spec import DEFAULT_SPEC
from server.campaign.conservatism.outcome import (
    OUTCOMES,
    SEVERE,
    OutcomeThresholds,
    classify_outcome,
)

TH = OutcomeThresholds.of(DEFAULT_SPEC)


def _run(**kw: Any) -> dict[str, Any]:
    base = {"reached": True, "monitor_kinds": [], "peak_tilt_deg": 3.0, "collapses": 0,
            "hub_contact_s": 0.0, "hub_contact_at_start": False, "max_wheel_lift_m": 0.01}
    return {**base, **kw}


def test_thresholds_come_from_the_rover_spec() -> None:
    assert TH.tip_over_deg == pytest.approx(math.degrees(DEFAULT_SPEC.tip_over_limit_rad))
    assert TH.tip_over_deg == pytest.approx(35.0)
    assert TH.wheel_lift_m == DEFAULT_SPEC.active_suspension_threshold_m == 0.10


@pytest.mark.parametrize(("run", "expected"), [
    (_run(), "clean"),
    (_run(peak_tilt_deg=35.5), "tip_over"),
    (_run(monitor_kinds=["tip_over"]), "tip_over"),
    (_run(collapses=1), "collapse"),
    (_run(monitor_kinds=["hub_snag"]), "hub_snag"),
    (_run(reached=False, hub_contact_s=0.05), "hub_snag"),
    (_run(monitor_kinds=["limb_saturation"]), "limb_saturation"),
    (_run(reached=False), "stuck"),
    (_run(reached=False, monitor_kinds=["no_progress", "overhang_stuck"]), "stuck"),
    (_run(max_wheel_lift_m=0.11), "wheel_lift"),
    (_run(max_wheel_lift_m=0.10), "clean"),
    (_run(hub_contact_s=0.05), "hub_contact"),
    (_run(hub_contact_at_start=True), "hub_contact"),
    (_run(monitor_kinds=["collapse"]), "clean"),  # the monitor's claim alone; truth decides
])
def test_each_outcome(run: dict[str, Any], expected: str) -> None:
    assert classify_outcome(run, TH) == expected


def test_worst_first_order() -> None:
    everything = _run(reached=False, monitor_kinds=["hub_snag", "limb_saturation", "tip_over"], collapses=2,
                      hub_contact_s=3.0, max_wheel_lift_m=0.5, hub_contact_at_start=True)
    assert classify_outcome(everything, TH) == "tip_over"
    assert classify_outcome({**everything, "monitor_kinds": ["hub_snag", "limb_saturation"]}, TH) == "collapse"
    assert classify_outcome({**everything, "monitor_kinds": ["limb_saturation"], "collapses": 0}, TH) == "hub_snag"
    assert classify_outcome(_run(max_wheel_lift_m=0.5, hub_contact_s=1.0), TH) == "wheel_lift"
    assert OUTCOMES[-1] == "clean" and "clean" not in SEVERE and "wheel_lift" not in SEVERE
