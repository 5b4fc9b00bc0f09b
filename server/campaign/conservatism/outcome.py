"""The physics outcome of a driven motion: one class per run, from its ``MotionRun`` record.

A run is judged on the simulator's truth and the failure monitor's events, worst first
(``OUTCOMES`` order); only "clean" counts as the physics driving the motion:

- ``tip_over``: the monitor's tip-over, or roll/pitch past ``RoverSpec.tip_over_limit_rad``;
- ``collapse``: a fragile crust patch broke under a wheel (truth);
- ``hub_snag``: the monitor's hub snag, or the motion not finished with a hub touching;
- ``limb_saturation``: the monitor's limb saturation (active suspension only);
- ``stuck``: the motion not finished in its time limit for any other reason;
- ``wheel_lift``: finished, but a wheel hung more than ``wheel_lift_m`` above the terrain;
- ``hub_contact``: finished, but a fork or hub touched the terrain;
- ``clean``: finished with none of the above.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from server.autonomy.rover_spec import RoverSpec

OUTCOMES: tuple[str, ...] = ("tip_over", "collapse", "hub_snag", "limb_saturation", "stuck",
                             "wheel_lift", "hub_contact", "clean")
"""Outcome classes, worst first (a run gets the first that applies)."""

SEVERE: frozenset[str] = frozenset({"tip_over", "collapse", "hub_snag", "limb_saturation", "stuck"})
"""Outcomes where the motion did not get done safely (the rest finished it)."""


@dataclass(frozen=True)
class OutcomeThresholds:
    """Numbers of the outcome rules.

    Attributes:
        tip_over_deg: Roll or pitch (deg) that counts as a tip-over.
        wheel_lift_m: A wheel hanging higher than this (m) is a wheel lift.
    """

    tip_over_deg: float
    wheel_lift_m: float

    @classmethod
    def of(cls, spec: RoverSpec) -> OutcomeThresholds:
        """The rover's tip-over limit, and its active-suspension threshold as the wheel lift:
        the contact spread beyond which the planner asks for active suspension."""
        return cls(math.degrees(spec.tip_over_limit_rad), spec.active_suspension_threshold_m)


def classify_outcome(run: Mapping[str, Any], thresholds: OutcomeThresholds) -> str:
    """The outcome class (``OUTCOMES``) of one ``MotionRun.to_dict()`` record."""
    kinds = set(run["monitor_kinds"])
    reached = bool(run["reached"])
    if "tip_over" in kinds or float(run["peak_tilt_deg"]) > thresholds.tip_over_deg:
        return "tip_over"
    if int(run["collapses"]) > 0:
        return "collapse"
    if "hub_snag" in kinds or (not reached and float(run["hub_contact_s"]) > 0.0):
        return "hub_snag"
    if "limb_saturation" in kinds:
        return "limb_saturation"
    if not reached:
        return "stuck"
    if float(run["max_wheel_lift_m"]) > thresholds.wheel_lift_m:
        return "wheel_lift"
    if float(run["hub_contact_s"]) > 0.0 or bool(run["hub_contact_at_start"]):
        return "hub_contact"
    return "clean"
