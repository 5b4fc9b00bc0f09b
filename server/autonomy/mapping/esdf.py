"""Signed distance field of an inside/outside voxel grid, computed near the surface.

Uses the ``edt`` package (exact anisotropic Euclidean distance transform, float32,
multi-threaded) on x-y tiles, each cropped in z to the band that holds its surface, so no
whole-height grid of distances is ever allocated. Distances are exact Euclidean distances
between voxel centres, shifted by half a voxel so the zero level lies on the faces between
inside and outside voxels, and truncated to ``truncation_m``.
"""

from __future__ import annotations

import math

import edt
import numpy as np

from server.autonomy.errors import InvalidInput


def _band_limits(tile: np.ndarray, halo: int) -> tuple[int, int] | None:
    """Return the z range [lo, hi) holding every inside/outside change of ``tile`` +- halo."""
    nz = tile.shape[2]
    change = tile[:, :, 1:] != tile[:, :, :-1]  # (.., nz-1): change between k and k+1
    layers = np.flatnonzero(change.any(axis=(0, 1)))
    if layers.size == 0:
        return None
    lo = max(0, int(layers[0]) - halo)
    hi = min(nz, int(layers[-1]) + 2 + halo)
    return lo, hi


def signed_distance(
    inside: np.ndarray,
    resolution_m: float,
    truncation_m: float,
    tile_voxels: int = 400,
    threads: int = 2,
) -> np.ndarray:
    """Truncated signed distance of a boolean inside mask (exact within the truncation).

    Args:
        inside: (nx, ny, nz) bool, True for voxels inside the terrain (solid).
        resolution_m: Voxel edge (m); voxels are cubes.
        truncation_m: Distances are exact up to this value and clipped to +-truncation_m (m).
        tile_voxels: Edge of the x-y tiles (voxels) processed one at a time.
        threads: Threads for ``edt``.

    Returns:
        (nx, ny, nz) float32 signed distance (m): positive outside, negative inside.
    """
    if inside.ndim != 3 or inside.dtype != np.bool_:
        raise InvalidInput(f"inside must be a 3-D bool array, got {inside.dtype} {inside.shape}")
    if not (resolution_m > 0 and truncation_m > 0):
        raise InvalidInput("resolution_m and truncation_m must be positive")
    nx, ny, nz = inside.shape
    halo = int(math.ceil(truncation_m / resolution_m)) + 1
    trunc = np.float32(truncation_m)
    half = np.float32(0.5 * resolution_m)
    out = np.empty(inside.shape, dtype=np.float32)
    aniso = (resolution_m, resolution_m, resolution_m)
    for x0 in range(0, nx, tile_voxels):
        x1 = min(nx, x0 + tile_voxels)
        for y0 in range(0, ny, tile_voxels):
            y1 = min(ny, y0 + tile_voxels)
            ax0, ax1 = max(0, x0 - halo), min(nx, x1 + halo)
            ay0, ay1 = max(0, y0 - halo), min(ny, y1 + halo)
            tile = inside[ax0:ax1, ay0:ay1, :]
            dst = out[x0:x1, y0:y1, :]
            band = _band_limits(tile, halo)
            if band is None:
                dst[...] = np.where(tile[x0 - ax0 : x1 - ax0, y0 - ay0 : y1 - ay0, :], -trunc, trunc)
                continue
            lo, hi = band
            # Above / below the band no label changes within the tile: one label each.
            dst[:, :, :lo] = -trunc if tile[0, 0, max(lo - 1, 0)] else trunc
            dst[:, :, hi:] = -trunc if tile[0, 0, min(hi, nz - 1)] else trunc
            sub = np.ascontiguousarray(tile[:, :, lo:hi])
            d_out = edt.edt(~sub, anisotropy=aniso, parallel=threads).astype(np.float32, copy=False)
            d_in = edt.edt(sub, anisotropy=aniso, parallel=threads).astype(np.float32, copy=False)
            d_out -= d_in  # one of them is 0 at every voxel
            d_out -= np.where(sub, -half, half)
            np.clip(d_out, -trunc, trunc, out=d_out)
            dst[:, :, lo:hi] = d_out[x0 - ax0 : x1 - ax0, y0 - ay0 : y1 - ay0, :]
    return out
