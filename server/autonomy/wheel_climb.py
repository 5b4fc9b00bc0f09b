"""Faces taller than the conformable feature height, measured as the wheel meets them.

Settling traces each wheel as a sphere straight down onto the terrain, so along a motion a
wheel's contact height follows the terrain smoothed by the wheel: at the foot of a vertical
face of height h the contact jumps by h - r (r the wheel radius) and then rolls up the last
r within one wheel radius of travel. The motion check's per-step rise limit
(``RoverSpec.conformable_feature_m``, 1.5 wheel diameters, what the active suspension
conforms to) therefore saw a 0.5 m ridge face as a 0.375 m step and let it pass; the rover
then snagged its hub on that face (the site-3 recovery benchmark, docs/benchmarks.md).

``steep_climbs`` measures the face itself: the rise of a wheel's contact within one wheel
diameter of horizontal travel (the smoothing width plus the 5 cm pose spacing), compared with
the conformable feature height: a climb steeper than 56 deg on average. Drops are left to
settling (a wheel can roll off a ledge the suspension absorbs). Frames: G, metres.
"""

from __future__ import annotations

import numpy as np

MAX_LAG = 6
"""Steps compared: a rise is measured from each pose to the next 1..MAX_LAG poses, which
spans a wheel diameter at the planner's 5 cm / 0.1 rad motion resolution."""


def steep_climbs(contacts: np.ndarray, max_rise_m: float, max_run_m: float,
                 same: np.ndarray | None = None, max_lag: int = MAX_LAG) -> np.ndarray:
    """(K,) True at pose k where some wheel climbs more than ``max_rise_m`` within ``max_run_m``.

    Args:
        contacts: (K, W, 3) wheel contacts in G, poses in driving order (NaN: no contact).
        max_rise_m: Tallest face a wheel may climb (m): the conformable feature height.
        max_run_m: Horizontal travel (m) over which a rise counts as one face: a wheel
            diameter (the settled contact smooths a vertical face over one radius).
        same: (K,) motion id per pose when several motions are concatenated; a window only
            counts inside one motion. None: all poses are one motion.
        max_lag: Furthest later pose compared.

    Returns:
        (K,) bool, True at the first pose of each offending window.
    """
    c = np.asarray(contacts, dtype=float)
    k = c.shape[0]
    flags = np.zeros(k, dtype=bool)
    for lag in range(1, min(max_lag, k - 1) + 1):
        rise = c[lag:, :, 2] - c[:-lag, :, 2]
        run = np.linalg.norm(c[lag:, :, :2] - c[:-lag, :, :2], axis=2)
        with np.errstate(invalid="ignore"):
            bad = ((rise > max_rise_m) & (run <= max_run_m)).any(axis=1)
        if same is not None:
            bad &= same[lag:] == same[:-lag]
        flags[:-lag] |= bad
    return flags
