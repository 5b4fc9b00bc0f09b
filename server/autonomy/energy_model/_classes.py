"""Terrain classes under the rover: slope, roughness and nodule density (the light part: the
feature grid type and the classes; computing the features, with scipy, is
``energy_model.terrain_features``).

The features of each cell of a top-surface height grid (``TerrainMap.elevation``, G frame,
metres) at ``TerrainFeatureConfig.resolution_m``:

- ``slope_deg``: the gradient of the heights smoothed over ``smooth_m`` (a Gaussian of that
  standard deviation; the rover's wheelbase scale), in degrees;
- ``roughness_m``: the RMS, over a ``window_m`` square, of the heights minus that smooth
  surface (what the wheels ride over);
- ``nodule_per_m2``: mounds per square metre over a ``nodule_window_m`` square: local maxima
  (over ``nodule_peak_m``) of the residual that stand ``nodule_min_m`` above the smooth surface.

A class bins each feature at a threshold (learned from the training data: the median over
driven distance, ``energy_model._learn``) into low (0) and high (1). The class code of
``(slope, roughness, nodule)`` bins is ``4 s + 2 r + n`` (0..7); coarser levels drop the
nodule bin, then the roughness bin (``class_at_level``). Unobserved cells (NaN heights over
more than half their window) are ``UNKNOWN``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from server.autonomy.errors import InvalidInput

FEATURES = ("slope_deg", "roughness_m", "nodule_per_m2")
"""The terrain features, in the order of the class bits (slope the most significant)."""
LEVELS = 3
"""Class levels: 3 = slope x roughness x nodules (8 classes), 2 = slope x roughness, 1 =
slope, 0 = one class."""
UNKNOWN = -1
"""Class code of an unobserved cell."""


@dataclass(frozen=True)
class TerrainFeatureConfig:
    """How the features are computed (lengths in metres)."""

    resolution_m: float = 0.10
    smooth_m: float = 0.50
    window_m: float = 1.0
    nodule_min_m: float = 0.03
    nodule_peak_m: float = 0.30
    nodule_window_m: float = 2.0

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class FeatureGrid:
    """Per-cell terrain features: cell (i, j) is centred at (x0 + i res, y0 + j res) in G.

    Attributes:
        values: (3, nx, ny) ``FEATURES`` per cell (NaN where unobserved).
    """

    x0: float
    y0: float
    resolution_m: float
    values: np.ndarray

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(i, j) of the nearest cell of each (x, y) row, clamped into the grid."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        nx, ny = self.values.shape[1:]
        i = np.clip(np.rint((p[:, 0] - self.x0) / self.resolution_m).astype(int), 0, nx - 1)
        j = np.clip(np.rint((p[:, 1] - self.y0) / self.resolution_m).astype(int), 0, ny - 1)
        return i, j

    def at(self, xy: np.ndarray) -> np.ndarray:
        """(N, 3) features at the (x, y) rows (G, m)."""
        i, j = self.cells(xy)
        return self.values[:, i, j].T


def classify(features: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Class codes (``4 s + 2 r + n``) of feature rows (..., 3); ``UNKNOWN`` where any is NaN."""
    f = np.asarray(features, dtype=float)
    t = np.asarray(thresholds, dtype=float).reshape(3)
    bits = (f > t).astype(int)
    code = 4 * bits[..., 0] + 2 * bits[..., 1] + bits[..., 2]
    return np.where(np.isnan(f).any(axis=-1), UNKNOWN, code)


def class_at_level(code: np.ndarray | int, level: int) -> np.ndarray:
    """The class of a level-3 code at a coarser level (the dropped bits cleared); UNKNOWN stays."""
    if not 0 <= level <= LEVELS:
        raise InvalidInput(f"class level must be 0..{LEVELS}, got {level}")
    c = np.asarray(code)
    mask = (0b111 << (LEVELS - level)) & 0b111
    return np.where(c < 0, UNKNOWN, c & mask)


def class_name(code: int, level: int = LEVELS) -> str:
    """A readable class name, e.g. 'slope-hi rough-lo nodule-hi' (level 3) or 'all' (level 0)."""
    if code < 0:
        return "unknown"
    words = [f"{w}-{'hi' if (code >> (2 - k)) & 1 else 'lo'}"
             for k, w in enumerate(("slope", "rough", "nodule")) if k < level]
    return " ".join(words) if words else "all"
