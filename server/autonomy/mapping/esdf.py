"""Signed distance field of an inside/outside voxel grid, computed near the surface.

Uses the ``edt`` package (exact anisotropic Euclidean distance transform, float32,
multi-threaded, multi-label) on x-y tiles, each cropped in z to the band that holds its surface, so no
whole-height grid of distances is ever allocated. Distances are exact Euclidean distances
between voxel centres, shifted by half a voxel so the zero level lies on the faces between
inside and outside voxels, and truncated to ``truncation_m``.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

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


def _edt_band(tile: np.ndarray, lo: int, hi: int, resolution_m: float, threads: int) -> np.ndarray:
    """Distance from each voxel of z in [lo, hi) of a tile to the nearest voxel centre of the
    other label (outside -> inside, inside -> outside): one two-label EDT, exactly the two
    binary EDTs' distances."""
    labels = tile[:, :, lo:hi].view(np.uint8) + np.uint8(1)  # 1 outside, 2 inside
    aniso = (resolution_m, resolution_m, resolution_m)
    out = edt.edt(labels, anisotropy=aniso, black_border=False, parallel=threads)
    return out.astype(np.float32, copy=False)


def signed_distance(
    inside: np.ndarray,
    resolution_m: float,
    truncation_m: float,
    tile_voxels: int = 400,
    threads: int = 2,
    zero_offset_voxels: float = 0.5,
) -> np.ndarray:
    """Truncated signed distance of a boolean inside mask (exact within the truncation).

    Each x-y tile (plus a halo of the truncation) runs one two-label EDT over the band from
    the lowest surface minus the truncation to the highest surface plus the truncation: the
    distance from each outside voxel to the nearest inside voxel centre and from each inside
    voxel to the nearest outside one. The nearest opposite voxel is always a boundary voxel,
    so both are exact. (Until session 10 this was two binary EDTs, one per side, over bands
    that together cover the same voxels; the distances are the same numbers.) A compiled pass
    (``map_kernels.signed_from_edt``) then shifts, clips and signs them into the output.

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
    # the compiled pass (numba): loaded when a map is built, not with terrain_map
    from server.autonomy.mapping.map_kernels import signed_from_edt

    nx, ny, nz = inside.shape
    halo = int(math.ceil(truncation_m / resolution_m)) + 1
    trunc = np.float32(truncation_m)
    off_out = np.float32(zero_offset_voxels * resolution_m)
    off_in = np.float32((1.0 - zero_offset_voxels) * resolution_m)
    out = np.empty(inside.shape, dtype=np.float32)
    tiles = [(x0, min(nx, x0 + tile_voxels), y0, min(ny, y0 + tile_voxels))
             for x0 in range(0, nx, tile_voxels) for y0 in range(0, ny, tile_voxels)]

    def distances(t: tuple[int, int, int, int]) -> tuple[np.ndarray, int, np.ndarray]:
        """The tile with its halo, the band's first layer and the band's EDT."""
        x0, x1, y0, y1 = t
        tile = inside[max(0, x0 - halo) : min(nx, x1 + halo), max(0, y0 - halo) : min(ny, y1 + halo), :]
        layers = _change_layers(tile)
        if layers is None:  # no surface in the tile: +-trunc everywhere
            return tile, 0, np.zeros(tile.shape[:2] + (0,), dtype=np.float32)
        # Above the band everything is outside, below it inside (no label change within the
        # truncation there).
        lo, hi = max(0, layers[0] - halo), min(nz, layers[1] + 2 + halo)
        return tile, lo, _edt_band(tile, lo, hi, resolution_m, threads)

    # The EDT holds the GIL, the compiled pass does not: a worker runs the next tile's EDT
    # while this thread signs the current one.
    with ThreadPoolExecutor(max_workers=1) as ex:
        pending = ex.submit(distances, tiles[0])
        for n, (x0, x1, y0, y1) in enumerate(tiles):
            tile, lo, dist = pending.result()
            if n + 1 < len(tiles):
                pending = ex.submit(distances, tiles[n + 1])
            ax0, ay0 = max(0, x0 - halo), max(0, y0 - halo)
            signed_from_edt(dist, tile, x0 - ax0, x1 - ax0, y0 - ay0, y1 - ay0, lo,
                            out[x0:x1, y0:y1, :], trunc, off_out, off_in)
    return out
