"""Placing undercut plates on ridge faces (site 3 overhangs).

A plate is a ledge: embedded in a ridge, it stands out from the ridge's vertical face over
ground that belongs to no ridge. Its underside sits ``clearance`` above the highest ground
node under the protruding part, its top stays at or below the crest it is embedded in.
"""

from __future__ import annotations

import numpy as np

from server.sim.sites.fields import SiteGrid
from server.sim.sites.profiles import SlabParams
from server.sim.sites.ridges import RidgeLayer, RidgeSamples
from server.sim.sites.slabs import Slab, ledge_polygon


def _nodes_in_box(grid: SiteGrid, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N, 2) int node indices whose positions lie in the axis-aligned box [lo, hi] (m)."""
    res = grid.resolution_m
    i0, j0 = np.clip(np.ceil(lo / res).astype(int), 0, grid.n - 1)
    i1, j1 = np.clip(np.floor(hi / res).astype(int), 0, grid.n - 1)
    ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
    return np.stack([ii.ravel(), jj.ravel()], axis=1)


def place_undercuts(
    rng: np.random.Generator,
    grid: SiteGrid,
    rs: RidgeSamples,
    layer: RidgeLayer,
    heights_m: np.ndarray,
    p: SlabParams,
) -> list[Slab]:
    """Place undercut plates on ridge faces.

    Args:
        rng: Random generator.
        grid: Site grid.
        rs: Ridge samples (curves, normals toward the vertical face).
        layer: Rasterised ridges (ridge id per node).
        heights_m: (nx, ny) final heightfield in G (m).
        p: Plate parameters.

    Returns:
        The placed plates (possibly none).
    """
    res = grid.resolution_m
    slabs: list[Slab] = []
    centres: list[np.ndarray] = []
    for r in range(rs.n_ridges):  # tens of ridges; work per ridge is vectorised
        idx = np.nonzero(rs.ridge == r)[0]
        if idx.size < 10:
            continue
        for _ in range(min(int(rng.poisson(p.per_ridge)), 3)):
            k = int(idx[int(rng.integers(int(0.2 * idx.size), int(0.8 * idx.size) + 1))])
            n = rs.normal[k]
            t = np.array([-n[1], n[0]])
            face = rs.xy_m[k] + n * rs.half_width_m[k]
            length = float(rng.uniform(*p.length_m))
            protrusion = float(rng.uniform(*p.protrusion_m))
            embed = float(min(0.2, 0.8 * rs.half_width_m[k]))
            clearance = float(rng.uniform(*p.clearance_m))
            thickness = float(rng.uniform(*p.thickness_m))
            poly = ledge_polygon(rng, face, n, length, protrusion, embed)
            centre = poly.mean(axis=0)
            if centres and np.min(np.linalg.norm(np.array(centres) - centre, axis=1)) < 2.0:
                continue
            if np.any(poly < 0.5) or np.any(poly > grid.size_m - 0.5):
                continue
            nodes = _nodes_in_box(grid, poly.min(axis=0), poly.max(axis=0))
            rel = nodes * res - face
            a = rel @ t
            b = rel @ n
            in_len = np.abs(a) <= 0.5 * length
            outer = nodes[in_len & (b > res) & (b <= protrusion * 1.1)]
            inner = nodes[in_len & (b >= -embed) & (b <= -res)]
            if len(outer) == 0 or len(inner) == 0:
                continue
            if np.any(layer.ridge_id[outer[:, 0], outer[:, 1]] >= 0):
                continue  # another ridge under the plate: not a clean overhang
            ground_max = float(heights_m[outer[:, 0], outer[:, 1]].max())
            crest_min = float(heights_m[inner[:, 0], inner[:, 1]].min())
            z_bottom = ground_max + clearance
            z_top = min(z_bottom + thickness, crest_min)
            if z_top - z_bottom < 0.04:
                continue
            slabs.append(Slab(poly, z_bottom, z_top))
            centres.append(centre)
    return slabs
