"""One recovery episode: the state the Navigator keeps from a snag to the replan after it.

A recoverable failure (``RECOVERABLE``) starts an episode: the rover stands still for
``RecoveryParams.stop_s``, a keep-out goes at the offending wheel, it backs away along the
track it drove before the event, and the episode ends with the first plan that succeeds
from there. A failed replan may back away further (``max_extra_backoffs``). Frames: poses
are world_from_rover in G, tracks (N, 2) xy in G; metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from server.autonomy.recovery import BackAway, KeepOut, RecoveryParams, keep_out_at_wheel
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose

RECOVERABLE = frozenset({"hub_snag", "overhang_stuck", "no_progress", "limb_saturation",
                         "collapse"})
"""Failure kinds recovery handles (a stuck wheel, a snagged hub, a wheel through a crust:
back out along the track and plan round the spot); others end the trial. Without recovery
each of them ends the trial, as in the paper."""

SNAG_KINDS = RECOVERABLE - {"collapse"}
"""The snags: a hub or wheel stuck (not the crust giving way). Issue 6's recovery must-show
counts the no-recovery runs that end on one of these."""

STALL_GRACE_S = 1.0
"""Stall-type events (RECOVERABLE) are ignored when no motion was commanded for this long."""


def event_kind(event: Any) -> str:
    """A failure event's kind as a string (a FailureEvent, or anything with ``kind``)."""
    k = getattr(event, "kind", event)
    return str(getattr(k, "value", k))


@dataclass
class RecoveryEpisode:
    """One recovery, from its failure event to the first plan that succeeds after it.

    Attributes:
        event: The failure (a FailureEvent, or any object with ``kind`` and ``wheel``).
        pose: world_from_rover at the event (G).
        vx_mps, wz_rad_s: The twist commanded when it happened.
        track_xy: (N, 2) the executed track before the event (G, m).
        stop_t0_s: When the rover began to stand still (s; a thermal hold moves it on).
        extra_backoffs: Further back-offs after failed replans, so far.
        backaway: The back-off under way (or the last one), None before the first.
        keep_out: The keep-out to place, at full size, once the back-off ends.
    """

    event: Any
    pose: Pose
    vx_mps: float
    wz_rad_s: float
    track_xy: np.ndarray
    stop_t0_s: float
    extra_backoffs: int = 0
    backaway: BackAway | None = None
    keep_out: KeepOut | None = None

    @property
    def kind(self) -> str:
        return event_kind(self.event)

    @property
    def wheel(self) -> int:
        """The offending limb 0-3, or -1 (unknown)."""
        return int(getattr(self.event, "wheel", -1))

    def stop_over(self, t_s: float, params: RecoveryParams) -> bool:
        """The rover has stood still for ``params.stop_s``."""
        return t_s - self.stop_t0_s >= params.stop_s

    def mark_spot(self, spec: RoverSpec, params: RecoveryParams, earlier: list[KeepOut]) -> KeepOut:
        """The keep-out at the offending wheel (placed when the back-off ends), kept here."""
        at = self.pose
        self.keep_out = keep_out_at_wheel(spec, params, at, self.wheel, self.vx_mps,
                                          self.wz_rad_s, at.z + params.keep_out_height_m,
                                          self.kind, earlier)
        return self.keep_out

    def back_away(self, pose: Pose, t_s: float, params: RecoveryParams, turn_rate_rad_s: float,
                  distance_m: float) -> BackAway:
        """Start reversing from pose along the part of the track before the event that the
        rover has not backed along yet (trailing points nearer the event than R is)."""
        track = self.track_xy
        ref = np.array([self.pose.x, self.pose.y])
        reach = float(np.hypot(pose.x - self.pose.x, pose.y - self.pose.y))
        n = len(track)
        while n > 0 and float(np.linalg.norm(track[n - 1] - ref)) < reach:
            n -= 1
        self.backaway = BackAway(track[:n], pose, t_s, params, turn_rate_rad_s, distance_m)
        return self.backaway

    def take_keep_out(self) -> KeepOut | None:
        """The keep-out to place now (once: a further back-off places none)."""
        k, self.keep_out = self.keep_out, None
        return k
