"""Cracked salt crust: polygonal (Voronoi) plates with raised rims along the cracks.

Salt-evaporite crust (paper IV, Fig. 4) breaks into polygonal plates; where two plates meet
the crust pushes up into a rim with a narrow crack between. Plates are Voronoi cells of
jittered seeds, their edges warped by smooth noise so they are not straight.
"""

from __future__ import annotations

from dataclasses import dataclass

import edt
import numpy as np
from scipy import ndimage

from server.sim.sites.fields import SiteGrid, smooth_noise


@dataclass(frozen=True)
class CrustParams:
    """Crust plate parameters (metres).

    Attributes:
        plate_size_m: Typical plate diameter.
        rim_height_m: (min, max) rim height above the plate, per plate.
        rim_width_m: Rim half-width (Gaussian sigma) next to the crack.
        crack_width_m: Half-width of the crack groove.
        crack_depth_m: Depth of the crack groove below the plate.
        tilt: Plate tilt (slope, dimensionless std).
        offset_m: Plate height offset std.
        warp_m: Amplitude of the edge warp.
    """

    plate_size_m: float
    rim_height_m: tuple[float, float]
    rim_width_m: float
    crack_width_m: float
    crack_depth_m: float
    tilt: float
    offset_m: float
    warp_m: float


@dataclass(frozen=True)
class CrustLayer:
    """Crust heights and plate labels on the site grid.

    Attributes:
        heights_m: (nx, ny) crust height relative to the base surface (m).
        plate_id: (nx, ny) int32 plate label.
        crack_distance_m: (nx, ny) distance to the nearest crack (m).
        n_plates: Number of plates.
        rim_max_m: Highest rim point above its plate (m).
    """

    heights_m: np.ndarray
    plate_id: np.ndarray
    crack_distance_m: np.ndarray
    n_plates: int
    rim_max_m: float


def _plate_seeds(rng: np.random.Generator, size_m: float, spacing_m: float) -> np.ndarray:
    """Jittered-grid seeds (N, 2) in metres covering [0, size_m]^2 with margin."""
    k = int(np.ceil(size_m / spacing_m)) + 2
    c = (np.arange(k) - 0.5) * spacing_m
    gx, gy = np.meshgrid(c, c, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    return pts + rng.uniform(-0.4, 0.4, pts.shape) * spacing_m


def crust_plates(rng: np.random.Generator, grid: SiteGrid, p: CrustParams) -> CrustLayer:
    """Generate the cracked crust layer.

    Args:
        rng: Random generator.
        grid: Site grid.
        p: Crust parameters.

    Returns:
        The crust layer (heights relative to the base surface, labels, crack distances).
    """
    res = grid.resolution_m
    n = grid.n
    seeds = _plate_seeds(rng, grid.size_m, p.plate_size_m)
    # Voronoi labels: nearest seed pixel via the EDT's index output (seeds may fall outside).
    pad = int(np.ceil(p.plate_size_m / res))
    seed_img = np.ones((n + 2 * pad, n + 2 * pad), dtype=bool)
    sidx = np.clip(np.rint(seeds / res).astype(np.int64) + pad, 0, n + 2 * pad - 1)
    label_img = np.full(seed_img.shape, -1, dtype=np.int32)
    seed_img[sidx[:, 0], sidx[:, 1]] = False
    label_img[sidx[:, 0], sidx[:, 1]] = np.arange(len(seeds), dtype=np.int32)
    near = ndimage.distance_transform_edt(seed_img, return_distances=False, return_indices=True)
    labels_padded = label_img[near[0], near[1]]
    # Warp the cells: sample labels at noise-displaced nodes so edges meander.
    warp_px = p.warp_m / res
    hi = n + 2 * pad - 1
    node = np.arange(n, dtype=np.float64)
    wi = np.rint(node[:, None] + pad + warp_px * smooth_noise(rng, grid, 0.7 * p.plate_size_m))
    wj = np.rint(node[None, :] + pad + warp_px * smooth_noise(rng, grid, 0.7 * p.plate_size_m))
    flat = np.clip(wi, 0, hi).astype(np.intp) * (hi + 1) + np.clip(wj, 0, hi).astype(np.intp)
    labels = np.take(labels_padded.ravel(), flat)
    del near, labels_padded, wi, wj, flat
    # Cracks: nodes whose label differs from a neighbour.
    crack = np.zeros((n, n), dtype=bool)
    crack[1:, :] |= labels[1:, :] != labels[:-1, :]
    crack[:, 1:] |= labels[:, 1:] != labels[:, :-1]
    if crack.any():
        d = edt.edt(~crack, anisotropy=(res, res), black_border=False, parallel=2)
    else:
        d = np.full((n, n), np.float32(grid.size_m))
    # Per-plate offset, tilt and rim height: plate = a + gx x + gy y on each plate.
    n_seeds = len(seeds)
    offset = rng.normal(0.0, p.offset_m, n_seeds)
    gx, gy = rng.normal(0.0, p.tilt, (2, n_seeds))
    rim_h = rng.uniform(p.rim_height_m[0], p.rim_height_m[1], n_seeds)
    a = offset - gx * seeds[:, 0] - gy * seeds[:, 1]
    x = (node * res)[:, None]
    y = (node * res)[None, :]
    heights = np.take(a, labels) + np.take(gx, labels) * x + np.take(gy, labels) * y
    rim_var = 0.75 + 0.25 * np.clip(smooth_noise(rng, grid, 0.5), -1.0, 1.0)
    z = (d - np.float32(p.crack_width_m)) / np.float32(p.rim_width_m)
    rim = np.take(rim_h, labels) * rim_var * np.exp(-(z * z))
    heights += rim
    heights -= np.where(d < p.crack_width_m, p.crack_depth_m * (1.0 - d / p.crack_width_m), 0.0)
    crack_d = d
    n_used = int(np.count_nonzero(np.bincount(labels.ravel(), minlength=n_seeds)))
    return CrustLayer(
        heights_m=heights,
        plate_id=labels.astype(np.int32),
        crack_distance_m=crack_d,
        n_plates=n_used,
        rim_max_m=float(rim.max()),
    )
