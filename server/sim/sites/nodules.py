"""Salt-evaporite nodules and pinnacles: irregular lumpy mounds stamped onto the crust.

Each nodule is a mound of peak height ``h`` over a footprint whose radius varies with angle
(random 2nd-4th harmonics), its surface roughened by a fine noise field so it is lumpy, not a
cone. Pinnacles are taller, narrower and pointed. Nodules cluster (a Thomas process: parents
with Gaussian-scattered children) as in the salt fields of the paper (Fig. 1, 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.sim.sites.fields import SiteGrid


@dataclass(frozen=True)
class NoduleParams:
    """Nodule population parameters (metres, per square metre).

    Attributes:
        density_per_m2: Mean nodules (incl. pinnacles) per m^2.
        height_m: (min, max) nodule peak height above the crust.
        radius_m: (min, max) nodule footprint radius.
        pinnacle_fraction: Fraction that are pinnacles.
        pinnacle_height_m: (min, max) pinnacle peak height.
        pinnacle_radius_m: (min, max) pinnacle footprint radius.
        cluster_fraction: Fraction of nodules scattered around cluster parents.
        cluster_sigma_m: Scatter of children around a parent.
    """

    density_per_m2: float
    height_m: tuple[float, float]
    radius_m: tuple[float, float]
    pinnacle_fraction: float = 0.0
    pinnacle_height_m: tuple[float, float] = (0.3, 0.6)
    pinnacle_radius_m: tuple[float, float] = (0.1, 0.2)
    cluster_fraction: float = 0.5
    cluster_sigma_m: float = 0.8


@dataclass(frozen=True)
class NoduleSet:
    """Placed nodules: arrays of length N (metres).

    Attributes:
        xy_m: (N, 2) centres in G.
        height_m: (N,) peak height above the crust.
        radius_m: (N,) mean footprint radius.
        pinnacle: (N,) bool, True for pinnacles.
    """

    xy_m: np.ndarray
    height_m: np.ndarray
    radius_m: np.ndarray
    pinnacle: np.ndarray

    def __len__(self) -> int:
        return int(self.height_m.size)

    def snapped(self, resolution_m: float) -> NoduleSet:
        """The nodules with centres moved to the nearest grid node (peaks land on nodes)."""
        xy = np.rint(self.xy_m / resolution_m) * resolution_m
        return NoduleSet(xy, self.height_m, self.radius_m, self.pinnacle)

    def keep(self, mask: np.ndarray) -> NoduleSet:
        """The nodules where ``mask`` (N,) is True."""
        return NoduleSet(self.xy_m[mask], self.height_m[mask], self.radius_m[mask], self.pinnacle[mask])


def sample_nodules(rng: np.random.Generator, size_m: float, p: NoduleParams) -> NoduleSet:
    """Sample nodule centres, heights and radii over a [0, size_m]^2 site."""
    n = int(rng.poisson(p.density_per_m2 * size_m * size_m))
    n_cluster = int(round(n * p.cluster_fraction))
    n_parents = max(1, n_cluster // 8)
    parents = rng.uniform(0.0, size_m, (n_parents, 2))
    children = parents[rng.integers(0, n_parents, n_cluster)] + rng.normal(
        0.0, p.cluster_sigma_m, (n_cluster, 2)
    )
    uniform = rng.uniform(0.0, size_m, (n - n_cluster, 2))
    xy = np.concatenate([children, uniform]) if n else np.zeros((0, 2))
    xy = np.mod(xy, size_m)
    pin = rng.random(n) < p.pinnacle_fraction
    # Heights skewed toward the low end (many small, few large), as observed in salt fields.
    u = rng.random(n) ** 1.5
    h = np.where(
        pin,
        p.pinnacle_height_m[0] + u * (p.pinnacle_height_m[1] - p.pinnacle_height_m[0]),
        p.height_m[0] + u * (p.height_m[1] - p.height_m[0]),
    )
    r = np.where(
        pin,
        rng.uniform(p.pinnacle_radius_m[0], p.pinnacle_radius_m[1], n),
        rng.uniform(p.radius_m[0], p.radius_m[1], n),
    )
    return NoduleSet(xy, h, r, pin)


def stamp_nodules(
    rng: np.random.Generator, grid: SiteGrid, nodules: NoduleSet, lump_noise: np.ndarray
) -> np.ndarray:
    """Rasterise nodules into a height field above the crust (overlaps: maximum).

    Vectorised per group of equal stamp size (a handful of groups), no per-node loops.

    Args:
        rng: Random generator (shape harmonics).
        grid: Site grid.
        nodules: The nodules to stamp.
        lump_noise: (nx, ny) unit-std fine noise that roughens the mound surfaces.

    Returns:
        (nx, ny) float64 heights above the crust (m), 0 off the nodules. The value at each
        nodule centre equals its peak height (before overlaps).
    """
    res = grid.resolution_m
    n_grid = grid.n
    field = np.zeros(n_grid * n_grid, dtype=np.float64)
    n = len(nodules)
    if n == 0:
        return field.reshape(grid.shape)
    amp = rng.uniform(0.0, 0.18, (n, 3))
    phase = rng.uniform(0.0, 2 * np.pi, (n, 3))
    harmonics = np.array([2.0, 3.0, 4.0])
    r_max = nodules.radius_m * (1.0 + amp.sum(axis=1))
    half_px = np.ceil(r_max / res).astype(np.int64) + 1
    centre = np.rint(nodules.xy_m / res).astype(np.int64)
    lump = lump_noise.ravel()
    for k in np.unique(half_px):
        sel = np.nonzero(half_px == k)[0]
        off = np.arange(-k, k + 1)
        oi2, oj2 = np.meshgrid(off, off, indexing="ij")
        oi, oj = oi2.ravel(), oj2.ravel()
        gi = centre[sel, 0:1] + oi[None, :]
        gj = centre[sel, 1:2] + oj[None, :]
        inside = (gi >= 0) & (gi < n_grid) & (gj >= 0) & (gj < n_grid)
        dx = gi * res - nodules.xy_m[sel, 0:1]
        dy = gj * res - nodules.xy_m[sel, 1:2]
        r = np.hypot(dx, dy)
        theta = np.arctan2(dy, dx)
        wobble = 1.0 + np.sum(
            amp[sel, None, :] * np.cos(harmonics * theta[:, :, None] + phase[sel, None, :]), axis=2
        )
        s = r / (nodules.radius_m[sel, None] * wobble)
        pin = nodules.pinnacle[sel, None]
        inner = np.clip(1.0 - s, 0.0, 1.0)
        prof = np.where(pin, inner**1.6, np.clip(1.0 - s * s, 0.0, 1.0) ** 1.5)
        flat = np.clip(gi, 0, n_grid - 1) * n_grid + np.clip(gj, 0, n_grid - 1)
        roughen = 1.0 + 0.25 * np.clip(s, 0.0, 1.0) * lump[flat]
        vals = nodules.height_m[sel, None] * prof * roughen
        keep = inside & (s < 1.0)
        np.maximum.at(field, flat[keep], vals[keep])
    return field.reshape(grid.shape)
