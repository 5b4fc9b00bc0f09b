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


def _change_layers(tile: np.ndarray) -> tuple[int, int] | None:
    """First and last k with an inside/outside change between k and k+1 (None if none)."""
    change = tile[:, :, 1:] != tile[:, :, :-1]
    layers = np.flatnonzero(change.any(axis=(0, 1)))
    if layers.size == 0:
        return None
    return int(layers[0]), int(layers[-1])


def _edt_band(
    tile: np.ndarray, lo: int, hi: int, outside: bool, resolution_m: float, threads: int
) -> np.ndarray:
    """EDT over z in [lo, hi) of the outside (or inside) voxels of a tile."""
    sub = np.logical_not(tile[:, :, lo:hi]) if outside else np.ascontiguousarray(tile[:, :, lo:hi])
    aniso = (resolution_m, resolution_m, resolution_m)
    # edt converts bool input to uint8 itself; handing it a uint8 view skips that copy.
    return edt.edt(sub.view(np.uint8), anisotropy=aniso, parallel=threads).astype(np.float32, copy=False)


def signed_distance(
    inside: np.ndarray,
    resolution_m: float,
    truncation_m: float,
    tile_voxels: int = 400,
    threads: int = 2,
    zero_offset_voxels: float = 0.5,
) -> np.ndarray:
    """Truncated signed distance of a boolean inside mask (exact within the truncation).

    Each x-y tile (plus a halo of the truncation) runs two EDTs: distances from outside
    voxels to the nearest inside voxel centre over the band from the lowest surface up to the
    highest surface plus the truncation, and distances from inside voxels to the nearest
    outside voxel over the band from the lowest surface minus the truncation to the highest.
    The nearest opposite voxel is always a boundary voxel, so both are exact.

    Args:
        inside: (nx, ny, nz) bool, True for voxels inside the terrain (solid).
        resolution_m: Voxel edge (m); voxels are cubes.
        truncation_m: Distances are exact up to this value and clipped to +-truncation_m (m).
        tile_voxels: Edge of the x-y tiles (voxels) processed one at a time.
        threads: Threads for ``edt``.
        zero_offset_voxels: Where the zero level sits between the last inside and the first
            outside voxel centre: 0.5 on the face between them (inside = centre below the
            surface), 0.0 on the inside voxel's centre (inside = voxel holds the surface).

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
    off_out = np.float32(zero_offset_voxels * resolution_m)
    off_in = np.float32((1.0 - zero_offset_voxels) * resolution_m)
    out = np.empty(inside.shape, dtype=np.float32)
    for x0 in range(0, nx, tile_voxels):
        x1 = min(nx, x0 + tile_voxels)
        for y0 in range(0, ny, tile_voxels):
            y1 = min(ny, y0 + tile_voxels)
            ax0, ax1 = max(0, x0 - halo), min(nx, x1 + halo)
            ay0, ay1 = max(0, y0 - halo), min(ny, y1 + halo)
            tile = inside[ax0:ax1, ay0:ay1, :]
            core = (slice(x0 - ax0, x1 - ax0), slice(y0 - ay0, y1 - ay0))
            dst = out[x0:x1, y0:y1, :]
            layers = _change_layers(tile)
            if layers is None:
                dst[...] = np.where(tile[core], -trunc, trunc)
                continue
            first, last = layers
            # Everything above the outside band is outside, everything below the inside band
            # inside (no label change within the truncation there).
            dst[...] = np.where(tile[core], -trunc, trunc)
            # Terrain-like tiles (solid below, open above) need the outside band only above
            # the lowest surface and the inside band only below the highest one.
            terrain = bool(tile[:, :, first].all()) and not tile[:, :, last + 1].any()
            lo = max(0, first - 1) if terrain else max(0, first - halo)
            hi = min(nz, last + 2 + halo)
            d = _edt_band(tile, lo, hi, True, resolution_m, threads)[core]
            d -= off_out
            np.minimum(d, trunc, out=d)
            np.copyto(dst[:, :, lo:hi], d, where=~tile[core][:, :, lo:hi])
            lo = max(0, first - halo)
            hi = min(nz, last + 2) if terrain else min(nz, last + 2 + halo)
            d = _edt_band(tile, lo, hi, False, resolution_m, threads)[core]
            d -= off_in
            np.minimum(d, trunc, out=d)
            np.negative(d, out=d)
            np.copyto(dst[:, :, lo:hi], d, where=tile[core][:, :, lo:hi])
    return out
