"""Loop closures between keyframes: revisit detection by position, verification by GICP.

A new keyframe is compared with the nearest older keyframe (by the pose graph's estimate)
that lies within ``loop_radius_m`` and at least ``loop_min_separation`` keyframes back. Its
cloud is registered to that keyframe's cloud with GICP (small_gicp); the relative pose is a
loop-closure edge if the fit is good and the correction small. Clouds are (N, 3) in R,
held by ``KeyframeClouds`` (older keyframes thinned by place); only keyframes that kept
their cloud are candidates.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

import numpy as np

from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.keyframe_clouds import KeyframeClouds
from server.autonomy.localization.registration import Registration, Target, preprocess, register
from server.autonomy.localization.se3 import inverse, rotation_angle

LOOP_MIN_FITNESS = 0.7
LOOP_MAX_RMSE_M = 0.05
LOOP_MAX_CORRECTION_M = 1.0
LOOP_ATTEMPT_EVERY = 5
"""Keyframes between two loop-closure attempts (bounds the cost)."""
TARGET_CACHE = 16
"""GICP targets (KD-tree + covariances) kept, least recently used dropped."""


class LoopCloser:
    """Finds and verifies loop closures; keeps a registration target per keyframe."""

    def __init__(self, config: SlamConfig) -> None:
        self.config = config
        self._targets: OrderedDict[int, Target] = OrderedDict()
        self._last_attempt = -LOOP_ATTEMPT_EVERY
        self.attempts = 0

    def target(self, key: int, clouds: KeyframeClouds) -> Target:
        """The (cached, least recently used dropped) GICP target of keyframe ``key``'s cloud."""
        if key in self._targets:
            self._targets.move_to_end(key)
        else:
            self._targets[key] = Target(clouds.get(key), self.config.odom_downsample_m)
            while len(self._targets) > TARGET_CACHE:
                self._targets.popitem(last=False)
        return self._targets[key]

    def verify(self, key_a: int, key_b: int, guess_a_from_b: np.ndarray,
               clouds: KeyframeClouds) -> Registration:
        """GICP of keyframe b's cloud onto keyframe a's from a guess (a_from_b)."""
        src = preprocess(clouds.get(key_b), self.config.odom_downsample_m)
        return register(self.target(key_a, clouds), src, guess_a_from_b, 1.0)

    def try_close(self, key: int, positions: np.ndarray, pose: Callable[[int], np.ndarray],
                  clouds: KeyframeClouds) -> tuple[int, np.ndarray, float, float] | None:
        """A verified loop (j, j_from_key, fitness, rmse) for keyframe ``key``, or None.

        Args:
            key: The new keyframe.
            positions: (key + 1, 3) latest keyframe positions in G (m).
            pose: Latest world_from_rover (4, 4) of a keyframe by key.
            clouds: The keyframe clouds.
        """
        cfg = self.config
        if key - self._last_attempt < LOOP_ATTEMPT_EVERY:
            return None
        old = key - cfg.loop_min_separation
        if old < 0:
            return None
        cand = np.asarray([k for k in clouds.stored_keys() if k <= old], dtype=int)
        if len(cand) == 0:
            return None
        d = np.linalg.norm(positions[cand, :2] - positions[key, :2], axis=1)
        j = int(cand[int(np.argmin(d))])
        if float(d.min()) > cfg.loop_radius_m:
            return None
        self._last_attempt = key
        self.attempts += 1
        guess = inverse(pose(j)) @ pose(key)
        reg = self.verify(j, key, guess, clouds)
        corr = inverse(guess) @ reg.target_from_source
        if (reg.fitness < LOOP_MIN_FITNESS or reg.inlier_rmse_m > LOOP_MAX_RMSE_M
                or np.linalg.norm(corr[:3, 3]) > LOOP_MAX_CORRECTION_M
                or rotation_angle(corr[:3, :3]) > np.radians(10.0)):
            return None
        return j, reg.target_from_source, reg.fitness, reg.inlier_rmse_m
