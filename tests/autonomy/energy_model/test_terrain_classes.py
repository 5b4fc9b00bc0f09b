"""Terrain features of a height grid: slope, roughness and nodule density."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.autonomy.energy_model import UNKNOWN, classify
from server.autonomy.energy_model.terrain_features import feature_grid


def test_an_incline_has_its_slope_and_no_roughness() -> None:
    res = 0.05
    x = np.arange(201) * res
    h = np.tile((x * math.tan(math.radians(10.0)))[:, None], (1, 201))
    fg = feature_grid(h, 0.0, 0.0, res)
    mid = fg.at(np.array([[5.0, 5.0]]))[0]
    assert mid[0] == pytest.approx(10.0, abs=0.1) and mid[1] < 1e-3 and mid[2] == 0.0


def test_nodules_are_counted_per_square_metre() -> None:
    res = 0.05
    n = 201
    x = np.arange(n) * res
    xx, yy = np.meshgrid(x, x, indexing="ij")
    h = np.zeros((n, n))
    centres = [(a, b) for a in (3.5, 4.5, 5.5, 6.5) for b in (3.5, 4.5, 5.5, 6.5)]  # 1 per m^2
    for cx, cy in centres:
        d = np.hypot(xx - cx, yy - cy)
        h = np.maximum(h, np.where(d < 0.15, 0.08 * np.cos(0.5 * np.pi * d / 0.15) ** 2, 0.0))
    fg = feature_grid(h, 0.0, 0.0, res)
    f = fg.at(np.array([[5.0, 5.0], [0.5, 0.5]]))
    assert f[0, 2] == pytest.approx(1.0, rel=0.05) and f[1, 2] == 0.0
    assert f[0, 1] > 0.005 > 1e-6 > f[1, 1]


def test_unobserved_cells_are_unknown() -> None:
    h = np.zeros((101, 101))
    h[:40] = np.nan
    fg = feature_grid(h, 0.0, 0.0, 0.05)
    codes = classify(fg.at(np.array([[0.5, 2.0], [4.0, 2.0]])), np.array([5.0, 0.01, 0.5]))
    assert codes.tolist() == [UNKNOWN, 0]
    with pytest.raises(ValueError, match="no observed cell"):
        feature_grid(np.full((5, 5), np.nan), 0.0, 0.0, 0.05)
