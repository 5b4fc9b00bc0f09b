"""The planner's verdict on a sampled motion, with the reason of a rejection.

The verdict is ``MotionChecker.verdict_code`` (the compiled motion kernel the planner runs)
on the straight motion start -> end with the rover facing the end at both ends, under a
one-mode policy: "passive" (locked limbs: an active-suspension pose is a rejection) or
"active" (every pose driven, and its step limit judged, in active suspension). The kernel's
failure codes are grouped into the report's reasons (``REASONS``).
"""

from __future__ import annotations

from dataclasses import dataclass

from server.autonomy.planner import motion_kernel as mk
from server.autonomy.planner.motion import MotionChecker, failure_text
from server.autonomy.settle import Settler
from server.autonomy.settle_types import SettleReason
from server.campaign.conservatism.sampler import MotionSample

MODES: tuple[str, ...] = ("passive", "active")
"""The two mobility modes every sample is judged and driven in."""

REASONS: tuple[str, ...] = ("settle", "limb", "body", "overhang", "face", "step", "mode", "hub")
"""Rejection reasons: a wheel that finds no observed ground, a pose off the map or tilted past
the planning limit (settle); the limb window (limb); no collision-free chassis height in the
window (body); a wheel under an overhang (overhang); a face taller than the mode's step
(face); a wheel rising more than the conformable feature between two poses (step); an
active-suspension pose in a passive motion (mode); a wheel hub closer to the mapped terrain
than ``RoverSpec.hub_clearance_m`` (hub)."""

REASON_OF_CODE: dict[int, str] = {
    int(SettleReason.UNOBSERVED): "settle",
    int(SettleReason.OUTSIDE_MAP): "settle",
    int(SettleReason.TOO_STEEP): "settle",
    int(SettleReason.LIMB_SATURATION): "limb",
    int(SettleReason.BODY_COLLISION): "body",
    int(SettleReason.OVERHANG): "overhang",
    mk.F_OVERHANG: "overhang",
    mk.F_FACE: "face",
    mk.F_RISE: "step",
    mk.F_ACTIVE_MODE: "mode",
    mk.F_HUB: "hub",
}


@dataclass(frozen=True)
class Verdict:
    """The planner's answer on one motion in one mode.

    Attributes:
        accepted: The motion is valid.
        reason: "" when accepted, else one of ``REASONS``.
        detail: The planner's own failure text ("" when accepted).
        code: The kernel's failure code (0 when accepted).
        pose: Index of the failing pose in driving order (-1: none).
        cost: Mode-weighted cost (m) when accepted, else inf.
    """

    accepted: bool
    reason: str
    detail: str
    code: int
    pose: int
    cost: float


def reason_of(code: int) -> str:
    """The report's reason of a kernel failure code (KeyError names an unknown code)."""
    try:
        return REASON_OF_CODE[int(code)]
    except KeyError:
        raise KeyError(f"motion kernel failure code {code} has no report reason; add it to "
                       "REASON_OF_CODE") from None


def mode_checkers(settler: Settler) -> dict[str, MotionChecker]:
    """One one-mode MotionChecker per mode of ``MODES`` on the settler's map."""
    return {m: MotionChecker(settler, modes=1, single_mode=m) for m in MODES}


def planner_verdict(checker: MotionChecker, sample: MotionSample) -> Verdict:
    """The verdict on ``sample`` (facing its end at both ends) by ``checker``."""
    h = sample.heading_rad
    s0 = (sample.start_xy[0], sample.start_xy[1], h)
    s1 = (sample.end_xy[0], sample.end_xy[1], h)
    ok, cost, code, pose = checker.verdict_code(s0, s1)
    if ok:
        return Verdict(True, "", "", 0, -1, cost)
    return Verdict(False, reason_of(code), failure_text(code, pose), code, pose, float("inf"))
