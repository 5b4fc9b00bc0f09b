"""Keyframe clouds kept for loop closure: every recent one, older ones thinned by place.

A loop closure registers a new keyframe's cloud to the cloud of an older keyframe that lies
near it, so old clouds must be kept; kept all, they grew with the mission (one downsampled
scan per keyframe, i.e. per 2.5 s or less). Here the newest ``keep_recent`` keyframes keep
their clouds; an older one keeps its cloud only if no older kept cloud lies within
``spacing_m`` of it (its pose is frozen by then, see ``PoseGraph``), so memory grows with
the ground covered, not with time. Clouds are (N, 3) float64 in R (m).
"""

from __future__ import annotations

import numpy as np

from server.autonomy.errors import InvalidInput


class KeyframeClouds:
    """Clouds of keyframes by key (see module docstring).

    Args:
        keep_recent: The newest keyframes whose clouds are always kept.
        spacing_m: Older kept clouds are at least this far apart in x-y (m).
    """

    def __init__(self, keep_recent: int, spacing_m: float) -> None:
        if int(keep_recent) < 1 or not spacing_m > 0:
            raise InvalidInput("keep_recent must be >= 1 and spacing_m > 0 m")
        self.keep_recent = int(keep_recent)
        self.spacing_m = float(spacing_m)
        self._clouds: dict[int, np.ndarray] = {}
        self._old_keys: list[int] = []  # thinned keyframes that kept their cloud
        self._old_xy = np.zeros((0, 2))
        self._n = 0

    def __len__(self) -> int:
        return len(self._clouds)

    def __contains__(self, key: int) -> bool:
        return key in self._clouds

    def add(self, key: int, cloud: np.ndarray, positions: np.ndarray) -> None:
        """Store keyframe ``key``'s cloud and thin the keyframe that just became old.

        Args:
            key: The new keyframe (keys come in order 0, 1, 2, ...).
            cloud: (N, 3) its cloud in R (m).
            positions: (key + 1, 3) latest positions of keyframes 0..key in G (m).
        """
        if key != self._n:
            raise InvalidInput(f"keyframe clouds come in key order: expected {self._n}, got {key}")
        self._clouds[key] = np.asarray(cloud, dtype=np.float64)
        self._n += 1
        old = key - self.keep_recent
        if old < 0 or old not in self._clouds:
            return
        xy = np.asarray(positions[old, :2], dtype=float)
        if len(self._old_keys) and \
                np.min(np.linalg.norm(self._old_xy - xy, axis=1)) < self.spacing_m:
            del self._clouds[old]
            return
        self._old_keys.append(old)
        self._old_xy = np.vstack([self._old_xy, xy])

    def get(self, key: int) -> np.ndarray:
        """(N, 3) cloud of a keyframe that kept one (not a copy: do not modify)."""
        if key not in self._clouds:
            raise InvalidInput(f"keyframe {key} has no stored cloud (thinned or unknown)")
        return self._clouds[key]

    def stored_keys(self) -> list[int]:
        """Keys with a stored cloud, oldest first."""
        return sorted(self._clouds)
