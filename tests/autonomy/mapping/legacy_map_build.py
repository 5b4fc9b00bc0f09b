"""The map build's numpy implementation as it was before the compiled kernels (session 10).

Kept verbatim (carving, the inside mask, the two-EDT signed distance) so that
``test_map_kernels_equivalence.py`` can compare the compiled build against it on small maps.
Not used by the server.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import edt
import numpy as np
from scipy import ndimage

from server.autonomy.errors import InvalidInput, MapBuildError
from server.autonomy.mapping.grid import GridSpec
from server.autonomy.mapping.integrator import IntegratorParams
from server.autonomy.terrain_map import FREE, OCCUPIED, UNOBSERVED

_RAY_CHUNK = 32768
_SLAB = 64

def carve_free(
    flat_state: np.ndarray,
    grid: GridSpec,
    origins: np.ndarray,
    hits: np.ndarray,
    params: IntegratorParams,
) -> None:
    """Mark the last ``carve_m`` of each beam FREE in ``flat_state`` (raveled, in place).

    Args:
        flat_state: Raveled (nx ny nz,) uint8 state grid.
        grid: Its placement.
        origins: (R, 3) scanner origins in G (m).
        hits: (R, 3) returns in G (m).
        params: Carving length and step.
    """
    nx, ny, nz = grid.shape
    res = grid.resolution_m
    step = params.carve_step_voxels
    n_samples = int(np.ceil(params.carve_m / (res * step)))
    if n_samples == 0 or len(hits) == 0:
        return
    org = np.asarray(grid.origin)
    dims = np.array([nx, ny, nz], dtype=np.float32)
    mult = (ny * nz, nz, 1)
    itype = np.int32 if grid.voxels < 2**31 - 1 else np.int64
    # Voxel units with +0.5, so that truncation of a non-negative value is the nearest centre.
    steps = (np.float32(0.5) + np.float32(step) * np.arange(n_samples, dtype=np.float32))[None]

    def carve_chunk(s: int) -> None:
        h = ((hits[s : s + _RAY_CHUNK] - org) / res + 0.5).astype(np.float32)
        o = ((origins[s : s + _RAY_CHUNK] - org) / res + 0.5).astype(np.float32)
        d = o - h
        length = np.linalg.norm(d, axis=1)
        d /= np.maximum(length, np.float32(1e-6))[:, None]
        t = np.minimum(steps, length[:, None])  # (R, n) voxels back from the hit
        # The segment is convex: an axis needs a per-sample check only if an end leaves the grid.
        lo_ok = (h >= 0).all(axis=0) & (o >= 0).all(axis=0)
        hi_ok = (h < dims).all(axis=0) & (o < dims).all(axis=0)
        lin = np.zeros(t.shape, dtype=itype)
        ok: np.ndarray | None = None
        for a in range(3):
            c = t * d[:, a : a + 1]
            c += h[:, a : a + 1]
            if not (lo_ok[a] and hi_ok[a]):
                inb = (c >= 0) & (c < dims[a])
                ok = inb if ok is None else ok & inb
                np.clip(c, 0, dims[a] - 1, out=c)
            ci = c.astype(itype)
            if mult[a] != 1:
                ci *= itype(mult[a])
            lin += ci
        flat_state[lin if ok is None else lin[ok]] = FREE

    starts = range(0, len(hits), _RAY_CHUNK)
    if len(starts) > 1 and params.threads > 1:
        # numpy releases the GIL in these loops; every writer stores the same value (FREE).
        with ThreadPoolExecutor(max_workers=params.threads) as ex:
            list(ex.map(carve_chunk, starts))
    else:
        for s in starts:
            carve_chunk(s)


def _column_extent(state: np.ndarray, fill_window: int) -> tuple[np.ndarray, np.ndarray]:
    """(kbot, ktop) of OCCUPIED voxels per column. A column without any takes the nearest
    such column's top, capped below its own lowest FREE voxel (so a scan shadow takes the
    ground of its surroundings but never rises into space that was seen to be empty)."""
    nx, ny, nz = state.shape
    ktop = np.empty((nx, ny), dtype=np.int32)
    kbot = np.empty((nx, ny), dtype=np.int32)
    kfree = np.empty((nx, ny), dtype=np.int32)  # lowest FREE voxel (nz if none)
    has = np.empty((nx, ny), dtype=bool)
    for x0 in range(0, nx, _SLAB):
        st = state[x0 : x0 + _SLAB]
        occ = st == OCCUPIED
        has[x0 : x0 + _SLAB] = occ.any(axis=2)
        ktop[x0 : x0 + _SLAB] = nz - 1 - np.argmax(occ[:, :, ::-1], axis=2)
        kbot[x0 : x0 + _SLAB] = np.argmax(occ, axis=2)
        free = st == FREE
        kfree[x0 : x0 + _SLAB] = np.where(free.any(axis=2), np.argmax(free, axis=2), nz)
    if not has.any():
        raise MapBuildError("no returns fell inside the map; check the cloud and the bounds")
    if not has.all():
        idx = ndimage.distance_transform_edt(~has, return_distances=False, return_indices=True)
        # A shadow is cast by something higher than the ground behind it, so take the lowest
        # observed top within ``fill_window`` columns where there is one (else the nearest),
        # and keep the ground below any free space observed in the column itself.
        filled = ktop[idx[0], idx[1]]
        low = ndimage.minimum_filter(np.where(has, ktop, np.int32(nz)), size=fill_window)
        filled = np.minimum(np.minimum(filled, low), kfree - 1)
        ktop = np.where(has, ktop, filled)
        kbot = np.where(has, kbot, filled + 1)
    return kbot, ktop


def inside_mask(state: np.ndarray, fill_window: int = 41) -> np.ndarray:
    """Solid voxels (bool, same shape as ``state``), decided column by column.

    A voxel is solid unless it is FREE, and: it is below the column's lowest return, or the
    nearest observed voxel above it is OCCUPIED (a surface continues down until observed free
    space, e.g. under an overhang). Columns without returns are solid up to the lowest top of
    the columns with returns within ``fill_window`` columns (the nearest one if none), capped
    below their own lowest FREE voxel.
    """
    nx, ny, nz = state.shape
    kbot, _ = _column_extent(state, fill_window)
    inside = np.empty(state.shape, dtype=bool)
    k_rev = np.arange(nz, dtype=np.int16)
    kk = np.arange(nz, dtype=np.int32)[None, None, :]
    for x0 in range(0, nx, _SLAB):
        st_r = state[x0 : x0 + _SLAB, :, ::-1]  # top of the column first
        idx = np.where(st_r != UNOBSERVED, k_rev, np.int16(-1))
        np.maximum.accumulate(idx, axis=2, out=idx)  # nearest observed voxel at or above
        above_occ = np.take_along_axis(st_r, np.maximum(idx, 0), axis=2) == OCCUPIED
        above_occ &= idx >= 0
        slab = above_occ[:, :, ::-1]
        slab |= kk < kbot[x0 : x0 + _SLAB, :, None]
        slab &= state[x0 : x0 + _SLAB] != FREE
        inside[x0 : x0 + _SLAB] = slab
    return inside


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
