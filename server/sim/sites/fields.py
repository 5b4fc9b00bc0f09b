"""Seeded random fields on a site grid: smooth noise, fractal noise, grid geometry.

All fields are (nx, ny) float arrays on the site grid: node ``(i, j)`` is at
``x = i * resolution_m``, ``y = j * resolution_m`` in G (metres).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class SiteGrid:
    """The node grid of a square site.

    Attributes:
        size_m: Side length (m); nodes span [0, size_m] in x and y.
        resolution_m: Node spacing (m).
    """

    size_m: float
    resolution_m: float

    @property
    def n(self) -> int:
        """Nodes per side."""
        return int(round(self.size_m / self.resolution_m)) + 1

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n, self.n)

    @property
    def coords_m(self) -> np.ndarray:
        """(n,) node coordinates along x (and y), metres."""
        return self.resolution_m * np.arange(self.n, dtype=np.float64)

    def to_index(self, xy_m: np.ndarray) -> np.ndarray:
        """Nearest node index of (N, 2) points (m), clipped into the grid -> (N, 2) int."""
        idx = np.rint(np.asarray(xy_m, dtype=np.float64) / self.resolution_m).astype(np.int64)
        return np.clip(idx, 0, self.n - 1)


def _bspline_matrix(n_fine: int, step: float, n_coarse: int) -> np.ndarray:
    """Dense (n_fine, n_coarse) cubic B-spline interpolation weights.

    Fine node ``k`` sits at coarse coordinate ``1 + k * step`` (one coarse knot of padding).
    """
    u = 1.0 + step * np.arange(n_fine)
    i0 = np.floor(u).astype(np.int64)
    t = u - i0
    w = np.stack(
        [
            (1 - t) ** 3 / 6.0,
            (3 * t**3 - 6 * t**2 + 4) / 6.0,
            (-3 * t**3 + 3 * t**2 + 3 * t + 1) / 6.0,
            t**3 / 6.0,
        ],
        axis=1,
    )
    m = np.zeros((n_fine, n_coarse), dtype=np.float64)
    rows = np.repeat(np.arange(n_fine), 4)
    cols = (i0[:, None] + np.arange(-1, 3)[None, :]).ravel()
    m[rows, np.clip(cols, 0, n_coarse - 1)] += w.ravel()
    return m


def smooth_noise(rng: np.random.Generator, grid: SiteGrid, feature_m: float) -> np.ndarray:
    """Zero-mean, unit-std smooth noise with correlation length ~``feature_m``.

    Coarse Gaussian knots every ``feature_m`` metres, cubic B-spline interpolated (separable,
    two matrix products), for ``feature_m`` >= 4 grid cells; finer features use a Gaussian
    filter of white noise.

    Args:
        rng: Random generator (consumed deterministically).
        grid: Site grid.
        feature_m: Feature size (m), > 0.

    Returns:
        (nx, ny) float64 field.
    """
    n = grid.n
    if feature_m < 4 * grid.resolution_m:
        white = rng.standard_normal(grid.shape).astype(np.float32)
        sigma_px = max(feature_m / grid.resolution_m / 2.0, 0.5)
        f = ndimage.gaussian_filter(white, sigma_px, mode="wrap").astype(np.float64)
    else:
        n_coarse = int(np.ceil(grid.size_m / feature_m)) + 4
        knots = rng.standard_normal((n_coarse, n_coarse)).astype(np.float32)
        w = _bspline_matrix(n, grid.resolution_m / feature_m, n_coarse).astype(np.float32)
        f = (w @ knots @ w.T).astype(np.float64)
    std = float(f.std())
    return (f - float(f.mean())) / (std if std > 0 else 1.0)


def fractal_noise(
    rng: np.random.Generator,
    grid: SiteGrid,
    largest_m: float,
    octaves: int,
    gain: float = 0.5,
) -> np.ndarray:
    """Sum of ``octaves`` smooth noises, feature size halving and amplitude x ``gain`` each.

    Returns:
        (nx, ny) float64 field normalised to unit std.
    """
    total = np.zeros(grid.shape, dtype=np.float64)
    amp = 1.0
    for k in range(octaves):
        total += amp * smooth_noise(rng, grid, largest_m / 2.0**k)
        amp *= gain
    return total / float(total.std() or 1.0)


def smoothstep(x: np.ndarray) -> np.ndarray:
    """Hermite smoothstep of x clipped to [0, 1]."""
    t = np.clip(x, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)
