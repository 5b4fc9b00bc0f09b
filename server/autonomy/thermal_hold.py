"""Thermal hold: stop and let the windings cool before a motor passes its thermal limit.

Part of recovery. A wheel or limb pressed against a face draws its saturation current
(75 A on site 3) and its winding gains about 5 C/s. On site 3 a knee jammed while the
rover steered on the spot after a back-off went from 89 C to past the 130 C limit in 7 s,
and overheating ends a trial. With the hold, when the hottest winding passes ``hold_c``
the navigator stops, releases the integrated limb targets (a jammed joint stops pushing)
and stands until the hottest winding is below ``resume_c``; then it re-plans from where it
stands, or goes on backing off. A hold that does not cool the motors within
``max_hold_s`` lets the navigator go on (the monitor's overheating check still ends the
trial if the limit is passed).

Temperatures in degrees C, times in seconds of the rover's clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from server.autonomy.errors import InvalidInput


@dataclass(frozen=True)
class ThermalHoldParams:
    """When to hold and when to go on.

    Attributes:
        enabled: Hold on (default; only while recovery is on).
        hold_margin_c: Hold when the hottest winding is within this of the limit (C).
        resume_margin_c: Go on once it is this far below the limit (C).
        max_hold_s: Longest hold (s); the next hold may start only after it cools below
            the resume temperature once.
    """

    enabled: bool = True
    hold_margin_c: float = 15.0
    resume_margin_c: float = 35.0
    max_hold_s: float = 240.0

    def validate(self) -> None:
        if not (math.isfinite(self.max_hold_s) and self.max_hold_s > 0):
            raise InvalidInput(f"ThermalHoldParams.max_hold_s must be > 0, got {self.max_hold_s}")
        if not (0 < self.hold_margin_c < self.resume_margin_c):
            raise InvalidInput(
                "ThermalHoldParams needs 0 < hold_margin_c < resume_margin_c, got "
                f"{self.hold_margin_c}, {self.resume_margin_c}")


class ThermalHold:
    """The hold's state machine; ``update`` says whether to stand still this tick.

    Args:
        limit_c: Winding thermal limit (RoverSpec.thermal.limit_c).
        params: Thresholds and the longest hold.
    """

    def __init__(self, limit_c: float, params: ThermalHoldParams) -> None:
        params.validate()
        self.params = params
        self.hold_c = float(limit_c) - params.hold_margin_c
        self.resume_c = float(limit_c) - params.resume_margin_c
        self.holding = False
        self.since_s = math.nan
        self.holds = 0
        self.held_s = 0.0
        self._armed = True  # False after a hold timed out, until the motors cool once

    def update(self, winding_temps_c: np.ndarray, t_s: float) -> tuple[bool, str]:
        """(hold this tick, transition) with transition "" | "start" | "end".

        Args:
            winding_temps_c: (4, 5) winding temperatures (C).
            t_s: Rover clock (s).
        """
        hottest = float(np.max(winding_temps_c))
        if not self.params.enabled:
            return False, ""
        if not self.holding:
            if hottest < self.resume_c:
                self._armed = True
            if self._armed and hottest >= self.hold_c:
                self.holding, self.since_s = True, t_s
                self.holds += 1
                return True, "start"
            return False, ""
        if hottest < self.resume_c or t_s - self.since_s >= self.params.max_hold_s:
            self._armed = hottest < self.resume_c
            self.holding = False
            self.held_s += t_s - self.since_s
            return False, "end"
        return True, ""
