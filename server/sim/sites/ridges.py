"""Ridges with vertical faces (site 3): meandering walls of uplifted salt crust.

Each ridge follows a smooth random curve. Across the curve it has a flat crest of half-width
``w``; on its *face* side it drops vertically (within one grid cell) to the ground, on the
other side it slopes down over ``back_m``. Rasterised for all nodes at once: the nearest
curve sample of every node comes from one Euclidean distance transform.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from server.sim.sites.fields import SiteGrid, smoothstep


@dataclass(frozen=True)
class RidgeParams:
    """Ridge population parameters (metres).

    Attributes:
        density_per_m2: Ridges per m^2 of site.
        length_m: (min, max) ridge length.
        height_m: (min, max) crest height above the ground.
        half_width_m: (min, max) crest half-width.
        back_m: (min, max) length of the sloping back side.
        curvature_per_m: Std of the heading change rate (rad/m).
    """

    density_per_m2: float
    length_m: tuple[float, float]
    height_m: tuple[float, float]
    half_width_m: tuple[float, float]
    back_m: tuple[float, float]
    curvature_per_m: float = 0.15


@dataclass(frozen=True)
class RidgeSamples:
    """Dense samples along all ridge curves (arrays of length M, metres).

    Attributes:
        xy_m: (M, 2) curve points in G.
        normal: (M, 2) unit normals pointing to the vertical face side.
        height_m: (M,) crest height.
        half_width_m: (M,) crest half-width.
        back_m: (M,) back slope length.
        ridge: (M,) int ridge index.
        n_ridges: Number of ridges.
    """

    xy_m: np.ndarray
    normal: np.ndarray
    height_m: np.ndarray
    half_width_m: np.ndarray
    back_m: np.ndarray
    ridge: np.ndarray
    n_ridges: int


def sample_ridges(rng: np.random.Generator, size_m: float, p: RidgeParams, step_m: float) -> RidgeSamples:
    """Sample ridge curves and their attributes, every ``step_m`` along each curve."""
    n_ridges = max(1, int(rng.poisson(p.density_per_m2 * size_m * size_m)))
    pts, nrm, hgt, wid, back, rid = [], [], [], [], [], []
    for _ in range(n_ridges):  # one iteration per ridge (tens), vectorised along the curve
        length = min(rng.uniform(*p.length_m), 0.8 * size_m)
        m = max(int(length / step_m), 4)
        s = np.linspace(0.0, length, m)
        kappa = np.interp(s, np.linspace(0, length, 6), rng.normal(0, p.curvature_per_m, 6))
        heading = rng.uniform(0, 2 * np.pi) + np.cumsum(kappa) * (length / m)
        steps = np.cumsum(np.stack([np.cos(heading), np.sin(heading)], 1) * (length / m), 0)
        lo = np.maximum(0.3 - steps.min(axis=0), 0.3)
        hi = np.minimum(size_m - 0.3 - steps.max(axis=0), size_m - 0.3)
        if np.any(hi <= lo):
            continue  # does not fit in the site at this heading
        xy = rng.uniform(lo, hi) + steps
        side = rng.choice([-1.0, 1.0])
        normal = side * np.stack([-np.sin(heading), np.cos(heading)], 1)
        envelope = 0.55 + 0.45 * smoothstep(np.minimum(s, length - s) / 0.8)
        h_knots = rng.uniform(p.height_m[0], p.height_m[1], 4)
        h = np.interp(s, np.linspace(0, length, 4), h_knots) * envelope
        w = np.interp(s, np.linspace(0, length, 3), rng.uniform(*p.half_width_m, 3))
        inside = np.all((xy > 0.0) & (xy < size_m), axis=1)
        if inside.sum() < 4:
            continue
        pts.append(xy[inside])
        nrm.append(normal[inside])
        hgt.append(h[inside])
        wid.append(w[inside])
        back.append(np.full(int(inside.sum()), rng.uniform(*p.back_m)))
        rid.append(np.full(int(inside.sum()), len(pts) - 1))
    if not pts:
        z = np.zeros((0, 2))
        return RidgeSamples(z, z, z[:, 0], z[:, 0], z[:, 0], np.zeros(0, np.int64), 0)
    return RidgeSamples(
        np.concatenate(pts), np.concatenate(nrm), np.concatenate(hgt), np.concatenate(wid),
        np.concatenate(back), np.concatenate(rid), len(pts),
    )


@dataclass(frozen=True)
class RidgeLayer:
    """Rasterised ridges.

    Attributes:
        heights_m: (nx, ny) ridge height above the ground (m), 0 off ridges.
        ridge_id: (nx, ny) int32 ridge index, -1 off ridges.
        distance_m: (nx, ny) distance to the nearest ridge curve (m).
        crest_m: (n_ridges,) measured max height of each ridge (m).
    """

    heights_m: np.ndarray
    ridge_id: np.ndarray
    distance_m: np.ndarray
    crest_m: np.ndarray


def rasterise_ridges(grid: SiteGrid, rs: RidgeSamples, crest_noise: np.ndarray) -> RidgeLayer:
    """Rasterise ridge samples onto the grid (vertical face, flat crest, sloping back)."""
    res = grid.resolution_m
    if rs.n_ridges == 0:
        zero = np.zeros(grid.shape)
        return RidgeLayer(zero, np.full(grid.shape, -1, np.int32), np.full(grid.shape, np.inf), np.zeros(0))
    idx = grid.to_index(rs.xy_m)
    sample_img = np.full(grid.shape, -1, dtype=np.int64)
    sample_img[idx[:, 0], idx[:, 1]] = np.arange(len(rs.height_m))
    dist_px, near = ndimage.distance_transform_edt(sample_img < 0, return_indices=True)
    # Only nodes within reach of a ridge (crest half-width + back slope) need the profile.
    reach_m = float(np.max(rs.half_width_m + rs.back_m)) + 2 * res
    ni, nj = np.nonzero(dist_px * res <= reach_m)
    k = sample_img[near[0, ni, nj], near[1, ni, nj]]
    del near
    dx = ni * res - rs.xy_m[k, 0]
    dy = nj * res - rs.xy_m[k, 1]
    d = np.hypot(dx, dy)
    u = dx * rs.normal[k, 0] + dy * rs.normal[k, 1]
    w = rs.half_width_m[k]
    h = rs.height_m[k] * (1.0 + 0.03 * np.clip(crest_noise[ni, nj], -2.0, 2.0))
    core = d <= w
    back = (~core) & (u < 0.0)
    slope = 1.0 - smoothstep((d - w) / rs.back_m[k])
    prof = np.where(core, h, np.where(back, h * slope, 0.0))
    heights = np.zeros(grid.shape)
    heights[ni, nj] = prof
    ridge_id = np.full(grid.shape, -1, dtype=np.int32)
    ridge_id[ni, nj] = np.where(prof > 0.0, rs.ridge[k], -1)
    distance = dist_px * res
    distance[ni, nj] = d
    crest = np.zeros(rs.n_ridges)
    hit = prof > 0.0
    np.maximum.at(crest, rs.ridge[k][hit], prof[hit])  # measured crest height per ridge
    return RidgeLayer(heights, ridge_id, distance, crest)
