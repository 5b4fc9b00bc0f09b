"""Per-cell mode cost weights of one map: the planner's view of a mode-cost model.

The motion kernel costs each straight pose step by the mean weight of its end poses, a
weight per mode. ``ModeCostGrid.weights[mode, i, j]`` is that weight at cell (i, j), centred at
(x0 + i res, y0 + j res) in G; a pose takes its nearest cell (clamped into the grid). The grid
is built once per map (``terrain_features.learned_cost_grid``: the map's terrain classes,
then a table look-up), so a motion check pays one array read per pose. ``fixed_cost_grid`` is the paper's
rule as a 1 x 1 grid: 1 passive, ``RoverSpec.active_suspension_cost_weight`` active everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.autonomy.energy_model._classes import UNKNOWN, FeatureGrid, classify
from server.autonomy.energy_model._model import ModeCostModel

FIXED_CELL_M = 1e9
"""Cell size of the fixed grid: one cell covers any map."""


@dataclass(frozen=True)
class ModeCostGrid:
    """Cost weights per mode and cell (see module docstring).

    Attributes:
        x0, y0, resolution_m: Grid placement in G (m).
        weights: (2, nx, ny) float64, row 0 passive, row 1 active; every weight >= 1.
        classes: (nx, ny) class codes (``UNKNOWN`` unobserved), or None for the fixed grid.
    """

    x0: float
    y0: float
    resolution_m: float
    weights: np.ndarray
    classes: np.ndarray | None = None

    def params(self) -> tuple[float, float, float]:
        """(x0, y0, resolution) for the kernel's parameter vector."""
        return self.x0, self.y0, self.resolution_m

    def at(self, x: np.ndarray, y: np.ndarray, mode: np.ndarray) -> np.ndarray:
        """Weights at poses (x, y) in G driven in ``mode`` (0 passive, 1 active)."""
        nx, ny = self.weights.shape[1:]
        i = np.clip(np.rint((np.asarray(x) - self.x0) / self.resolution_m).astype(int), 0, nx - 1)
        j = np.clip(np.rint((np.asarray(y) - self.y0) / self.resolution_m).astype(int), 0, ny - 1)
        return self.weights[(np.asarray(mode) != 0).astype(int), i, j]


def fixed_cost_grid(active_weight: float) -> ModeCostGrid:
    """The fixed factor: weight 1 passive and ``active_weight`` active, everywhere."""
    w = np.array([1.0, float(active_weight)]).reshape(2, 1, 1)
    return ModeCostGrid(0.0, 0.0, FIXED_CELL_M, np.ascontiguousarray(w))


def grid_from_features(model: ModeCostModel, features: FeatureGrid) -> ModeCostGrid:
    """The model's weights on a feature grid (unobserved cells: the mode's overall J/m)."""
    code = classify(np.moveaxis(features.values, 0, -1), model.threshold_array())
    table = model.weights()  # column 8 = UNKNOWN's (-1 indexes the last column)
    w = table[:, np.where(code == UNKNOWN, -1, code)]
    return ModeCostGrid(features.x0, features.y0, features.resolution_m,
                        np.ascontiguousarray(w, dtype=np.float64), code)
