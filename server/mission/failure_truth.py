"""A stuck wheel's failure class as an observer would give it: hub snag or face/overhang.

The onboard monitor (``server.autonomy.failure_detectors.StuckDetector``) tells a hub snag
from a wheel stuck on a vertical face or under an overhang by the steering-joint torque:
above 6 N m it is a hub snag. Driven into a face or under a plate the simulated wheel's
steering joint carries 7-30 N m as well, while no hub touches anything
(``scripts/failure_mix.py``), so every face and overhang was counted a hub snag, and the
campaigns never showed the paper's "overhang/vertical" class (9 of its 24 failures).

The paper's classes were given by the field team, who saw what the wheel had caught on. A
world that knows the truth (the simulator: which rover links touch the terrain) can do the
same: :class:`StuckTruth`. The mission records, beside the monitor's kind, the kind an
observer would give (``kind_truth`` on events, ``failure_class_truth`` in the result); the
campaign's tables count the observer's class. The navigator still acts on the monitor's
kind (it knows no truth).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from server.autonomy.failure_types import FailureKind

STUCK_KINDS = frozenset({FailureKind.HUB_SNAG.value, FailureKind.OVERHANG_STUCK.value})
"""The monitor's kinds an observer re-classifies: the two ways a wheel gets stuck."""


@runtime_checkable
class StuckTruth(Protocol):
    """A world that can say whether a hub or fork of the rover touches the terrain now."""

    def hub_touching(self) -> bool:
        """Whether any wheel's fork or hub is in contact with the terrain (truth)."""
        ...


def observed_kind(kind: str, world: object) -> str | None:
    """The kind an observer gives a failure the monitor reported as ``kind``, or None when
    the world cannot tell (not a ``StuckTruth``) or the kind is not a stuck wheel.

    A stuck wheel is a hub snag when a hub or fork touches the terrain, else a wheel
    stuck on a face or under an overhang (``overhang_stuck``).
    """
    if kind not in STUCK_KINDS or not isinstance(world, StuckTruth):
        return None
    return FailureKind.HUB_SNAG.value if world.hub_touching() else FailureKind.OVERHANG_STUCK.value
