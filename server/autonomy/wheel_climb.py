"""Faces taller than a wheel can climb, measured as the settled wheel meets them.

Settling traces each wheel as a sphere straight down onto the terrain, so along a motion a
wheel's contact height follows the terrain smoothed by the wheel: at the foot of a vertical
face of height h the contact jumps by h - r (r the wheel radius, when h > r) and then rolls
up the rest within one wheel radius of travel. A face is therefore a rise of h within about
one radius of travel (plus the motion's pose spacing).

How tall a face a wheel rolls up is a property of the wheel, not of the suspension: the
conformable feature height (``RoverSpec.conformable_feature_m``, 0.375 m) is what the
limbs conform to, but in the simulator the rear wheels stall head-on at a vertical 0.175 m
step with active suspension and at 0.125 m with locked limbs (``RoverSpec.step_climb_active_m``
/ ``step_climb_passive_m``, tests/sim/test_step_climb.py); less steep faces go higher
(0.3 m at 60 deg). The motion checker used the conformable height, and the site-3 rover
stalled against 0.2-0.26 m faces (docs/benchmarks.md). It now refuses a wheel climb that
rises more than the step of the mode it is driven in within two wheel diameters and holds
a part steeper than ``RoverSpec.face_slope_deg`` (35 deg) over a wheel radius plus one pose
step (or rising more than the step there): a face, not a slope. That is conservative on steep but climbable faces, because the survey map smooths
faces (a 70 deg face of 0.2 m looked like 0.12-0.13 m per 0.175 m of travel). Drops are left to
settling (a wheel rolls off a ledge the suspension absorbs). Frames: G, metres.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.settle_types import MODE_ACTIVE

MAX_LAG = 12
"""Steps compared: a rise is measured from each pose to the next 1..MAX_LAG poses, which
spans two wheel diameters at the planner's 5 cm / 0.1 rad motion resolution."""


def _window_rises(c: np.ndarray, same: np.ndarray | None,
                  max_lag: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(lag, (K - lag, W) rise, (K - lag, W) run) for every lag; NaN rise where the window
    spans two motions. Computed once and read by both the steep and the tall test."""
    out = []
    for lag in range(1, min(max_lag, c.shape[0] - 1) + 1):
        rise = c[lag:, :, 2] - c[:-lag, :, 2]
        if same is not None:
            rise = np.where((same[lag:] != same[:-lag])[:, None], np.nan, rise)
        out.append((lag, rise, np.linalg.norm(c[lag:, :, :2] - c[:-lag, :, :2], axis=2)))
    return out


def steep_climbs(contacts: np.ndarray, max_rise_m: float | np.ndarray, max_run_m: float,
                 same: np.ndarray | None = None, max_lag: int = MAX_LAG,
                 steep_rise_m: float | None = None, steep_run_m: float | None = None) -> np.ndarray:
    """(K,) True at pose k where some wheel climbs a face taller than ``max_rise_m``.

    A face is a rise of more than ``max_rise_m`` within ``max_run_m`` of travel that holds a
    steep part: a rise of more than ``steep_rise_m`` (or of the step limit there, if that
    is lower: a face just above the step is still a face) within ``steep_run_m`` starting
    inside it. Without ``steep_rise_m`` every tall rise counts. A long gentle slope is not a
    face. The steep part only has to start inside the tall window, so a gentle rise that
    runs into a separate, climbable step may be refused too (conservative).

    Args:
        contacts: (K, W, 3) wheel contacts in G, poses in driving order (NaN: no contact).
        max_rise_m: Tallest face a wheel may climb (m): one value, or (K,) per pose (the
            step the rover climbs in the mode it drives that pose in). A window from pose
            k to pose k + lag uses the larger of its two ends' limits: the tracker drives a
            whole segment in active suspension when any of its poses needs it, and a
            face's top pose does.
        max_run_m: Horizontal travel (m) over which a rise counts as one face.
        same: (K,) motion id per pose when several motions are concatenated; a window only
            counts inside one motion. None: all poses are one motion.
        max_lag: Furthest later pose compared.
        steep_rise_m, steep_run_m: The steep part (m, m): the settled contact smooths a
            vertical face over one wheel radius, so a run of a radius plus a pose step.

    Returns:
        (K,) bool, True at the first pose of each offending window.

    Raises:
        InvalidInput: ``max_rise_m`` is an array whose length is not K.
    """
    c = np.asarray(contacts, dtype=float)
    k = c.shape[0]
    rise_limit = np.asarray(max_rise_m, dtype=float)
    if rise_limit.ndim and rise_limit.shape != (k,):
        raise InvalidInput(f"max_rise_m must be one value or one per pose ({k}), got shape "
                           f"{rise_limit.shape}")
    limit = np.broadcast_to(rise_limit, (k,))
    flags = np.zeros(k, dtype=bool)
    if k < 2:
        return flags
    windows = _window_rises(c, same, max_lag)
    steep_cs: np.ndarray | None = None
    if steep_rise_m is not None:
        steep_run = steep_run_m if steep_run_m is not None else max_run_m
        steep = np.zeros(c.shape[:2], dtype=bool)  # (K, W) a steep part starts at pose j
        for lag, rise, run in windows:
            cap = np.minimum(np.maximum(limit[lag:], limit[:-lag]), steep_rise_m)[:, None]
            with np.errstate(invalid="ignore"):
                steep[:-lag] |= (rise > cap) & (run <= steep_run)
        steep_cs = np.concatenate([np.zeros((1, c.shape[1]), dtype=np.int64),
                                   np.cumsum(steep, axis=0)])
    for lag, rise, run in windows:
        cap = np.maximum(limit[lag:], limit[:-lag])[:, None]
        with np.errstate(invalid="ignore"):
            bad = (rise > cap) & (run <= max_run_m)
        if steep_cs is not None:  # a steep part starts at one of poses k .. k + lag - 1
            bad &= (steep_cs[lag:k] - steep_cs[:k - lag]) > 0
        flags[:-lag] |= bad.any(axis=1)
    return flags


def step_limits_m(mode: np.ndarray, passive_m: float, active_m: float) -> np.ndarray:
    """(K,) the tallest step a wheel climbs at each pose, from its driven mode codes.

    Args:
        mode: (K,) int mode codes (``settle_types.MODE_ACTIVE`` = active suspension).
        passive_m: Step climbed with locked limbs (m).
        active_m: Step climbed with active suspension (m).
    """
    return np.where(np.asarray(mode) == MODE_ACTIVE, active_m, passive_m)
