"""Computing the terrain features of a height grid or a TerrainMap (scipy.ndimage), and the
per-cell mode weights of a map from them (``learned_cost_grid``).

Kept apart from the package's light modules: ``server.mission`` reads model files through
``energy_model`` on every import, and only a learner or a planner computes features.
See ``_classes`` for what the features are.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from server.autonomy.energy_model._classes import FeatureGrid, TerrainFeatureConfig
from server.autonomy.energy_model._cost_grid import ModeCostGrid, grid_from_features
from server.autonomy.energy_model._model import ModeCostModel
from server.autonomy.errors import InvalidInput


def feature_grid(heights: np.ndarray, x0: float, y0: float, resolution_m: float,
                 config: TerrainFeatureConfig | None = None) -> FeatureGrid:
    """The features of a height grid ``heights[i, j]`` at (x0 + i res, y0 + j res), resampled
    to ``config.resolution_m`` (nearest cell). NaN heights are unobserved.

    Raises:
        InvalidInput: not a 2-D grid, a non-positive resolution, or nothing observed.
    """
    cfg = config or TerrainFeatureConfig()
    h = np.asarray(heights, dtype=float)
    if h.ndim != 2 or min(h.shape) < 2:
        raise InvalidInput(f"heights must be a 2-D grid of at least 2 x 2, got shape {h.shape}")
    if not resolution_m > 0:
        raise InvalidInput(f"resolution_m must be > 0, got {resolution_m}")
    step = max(1, int(round(cfg.resolution_m / resolution_m)))
    h = h[::step, ::step]
    res = resolution_m * step
    seen = np.isfinite(h)
    if not seen.any():
        raise InvalidInput("the height grid holds no observed cell: terrain classes need a map")
    if not seen.all():  # fill the holes with the nearest observed height (marked unknown below)
        idx = ndimage.distance_transform_edt(~seen, return_distances=False, return_indices=True)
        h = h[tuple(idx)]
    win = max(1, int(round(cfg.window_m / res)))
    smooth = ndimage.gaussian_filter(h, cfg.smooth_m / res, mode="nearest")
    gx, gy = np.gradient(smooth, res)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    resid = h - smooth
    rough = np.sqrt(np.maximum(ndimage.uniform_filter(resid * resid, win, mode="nearest"), 0.0))
    peak = max(1, int(round(cfg.nodule_peak_m / res)))
    peaks = (resid >= ndimage.maximum_filter(resid, peak, mode="nearest")) & (resid > cfg.nodule_min_m)
    nwin = max(1, int(round(cfg.nodule_window_m / res)))
    nodules = ndimage.uniform_filter(peaks.astype(float), nwin, mode="nearest") / (res * res)
    observed = ndimage.uniform_filter(seen.astype(float), win, mode="nearest") >= 0.5
    values = np.stack([slope, rough, nodules])
    values[:, ~observed] = np.nan
    return FeatureGrid(float(x0), float(y0), float(res), values)


def terrain_feature_grid(terrain_map: object, config: TerrainFeatureConfig | None = None) -> FeatureGrid:
    """The features of a TerrainMap's top surface (``TerrainMap.elevation``)."""
    elev = terrain_map.elevation()  # type: ignore[attr-defined]
    return feature_grid(elev.heights, elev.x0, elev.y0, elev.resolution_m, config)



def learned_cost_grid(model: ModeCostModel, terrain_map: object) -> ModeCostGrid:
    """The model's weights over a TerrainMap (its top surface's terrain classes)."""
    return grid_from_features(model, terrain_feature_grid(terrain_map, model.features()))
