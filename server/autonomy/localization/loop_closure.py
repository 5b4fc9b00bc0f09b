"""Loop closures between keyframes: revisit detection by position, verification by GICP.

A new keyframe is compared with the nearest older keyframe (by the pose graph's estimate)
that lies within ``loop_radius_m`` and at least ``loop_min_separation`` keyframes back. Its
cloud is registered to that keyframe's cloud with GICP (small_gicp); the relative pose is a
loop-closure edge if the fit is good and the correction small. Clouds are (N, 3) in R.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.registration import Registration, Target, preprocess, register
from server.autonomy.localization.se3 import inverse, rotation_angle

LOOP_MIN_FITNESS = 0.7
LOOP_MAX_RMSE_M = 0.05
LOOP_MAX_CORRECTION_M = 1.0
LOOP_ATTEMPT_EVERY = 5
"""Keyframes between two loop-closure attempts (bounds the cost)."""


class LoopCloser:
    """Finds and verifies loop closures; keeps a registration target per keyframe."""

    def __init__(self, config: SlamConfig) -> None:
        self.config = config
        self._targets: dict[int, Target] = {}
        self._last_attempt = -LOOP_ATTEMPT_EVERY
        self.attempts = 0

    def target(self, key: int, clouds: list[np.ndarray]) -> Target:
        """The (cached) GICP target of keyframe ``key``'s cloud."""
        if key not in self._targets:
            self._targets[key] = Target(clouds[key], self.config.odom_downsample_m)
        return self._targets[key]

    def verify(self, key_a: int, key_b: int, guess_a_from_b: np.ndarray,
               clouds: list[np.ndarray]) -> Registration:
        """GICP of keyframe b's cloud onto keyframe a's from a guess (a_from_b)."""
        src = preprocess(clouds[key_b], self.config.odom_downsample_m)
        return register(self.target(key_a, clouds), src, guess_a_from_b, 1.0)

    def try_close(self, key: int, poses: list[np.ndarray],
                  clouds: list[np.ndarray]) -> tuple[int, np.ndarray, float, float] | None:
        """A verified loop (j, j_from_key, fitness, rmse) for keyframe ``key``, or None."""
        cfg = self.config
        if key - self._last_attempt < LOOP_ATTEMPT_EVERY:
            return None
        old = key - cfg.loop_min_separation
        if old < 0:
            return None
        pos = np.stack([p[:3, 3] for p in poses[: old + 1]])
        d = np.linalg.norm(pos[:, :2] - poses[key][:2, 3], axis=1)
        j = int(np.argmin(d))
        if d[j] > cfg.loop_radius_m:
            return None
        self._last_attempt = key
        self.attempts += 1
        guess = inverse(poses[j]) @ poses[key]
        reg = self.verify(j, key, guess, clouds)
        corr = inverse(guess) @ reg.target_from_source
        if (reg.fitness < LOOP_MIN_FITNESS or reg.inlier_rmse_m > LOOP_MAX_RMSE_M
                or np.linalg.norm(corr[:3, 3]) > LOOP_MAX_CORRECTION_M
                or rotation_angle(corr[:3, :3]) > np.radians(10.0)):
            return None
        return j, reg.target_from_source, reg.fitness, reg.inlier_rmse_m
