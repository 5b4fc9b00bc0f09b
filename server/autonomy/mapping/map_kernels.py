"""Compiled (numba) loops of the map build: beam carving, column scans, the SDF's final pass.

Each function does what a numpy step of the build did, operation for operation and in the
same precision (the beam samples in float32, as ``carve_free`` computed them over arrays), so
the map is the one the numpy build made (``tests/autonomy/mapping/test_map_kernels.py``
compares them with the numpy code kept in ``tests/autonomy/mapping/legacy_map_build.py``).
The loops write no temporaries the size of the batch and release the GIL: callers split the
work over threads (``IntegratorParams.threads``).
"""

from __future__ import annotations

import numba
import numpy as np

from server.autonomy.jit import JIT
from server.autonomy.mapping.voxels import FREE, OCCUPIED, UNOBSERVED


@numba.njit(**JIT)
def carve_rays(
    flat_state: np.ndarray, hits: np.ndarray, origins: np.ndarray, org: np.ndarray,
    res: float, steps: np.ndarray, shape: np.ndarray, r0: int, r1: int,
) -> None:  # pragma: no cover - compiled
    """Mark FREE the beam samples of rays ``r0:r1`` (see ``integrator.carve_free``).

    ``hits`` (R, 3) float64 in G; ``origins`` (R, 3), or (1, 3) for one scanner position;
    ``steps`` (n,) float32 voxels back from the hit (``0.5 + step * arange(n)``).
    """
    nx, ny, nz = shape[0], shape[1], shape[2]
    dims = (np.float32(nx), np.float32(ny), np.float32(nz))
    one_origin = origins.shape[0] == 1
    tiny = np.float32(1e-6)
    zero = np.float32(0.0)
    for i in range(r0, r1):
        ro = 0 if one_origin else i
        # Voxel units with +0.5 (float64, then float32): truncation is the nearest centre.
        hx = np.float32((hits[i, 0] - org[0]) / res + 0.5)
        hy = np.float32((hits[i, 1] - org[1]) / res + 0.5)
        hz = np.float32((hits[i, 2] - org[2]) / res + 0.5)
        ox = np.float32((origins[ro, 0] - org[0]) / res + 0.5)
        oy = np.float32((origins[ro, 1] - org[1]) / res + 0.5)
        oz = np.float32((origins[ro, 2] - org[2]) / res + 0.5)
        dx, dy, dz = ox - hx, oy - hy, oz - hz
        length = np.sqrt((dx * dx + dy * dy) + dz * dz)
        inv = max(length, tiny)
        dx, dy, dz = dx / inv, dy / inv, dz / inv
        for j in range(steps.shape[0]):
            t = min(steps[j], length)
            cx = t * dx
            cx += hx
            cy = t * dy
            cy += hy
            cz = t * dz
            cz += hz
            if cx < zero or cx >= dims[0] or cy < zero or cy >= dims[1] or cz < zero or cz >= dims[2]:
                continue
            lin = (np.int64(cx) * ny + np.int64(cy)) * nz + np.int64(cz)
            flat_state[lin] = FREE


@numba.njit(**JIT)
def column_stats(
    state: np.ndarray, x0: int, x1: int, has: np.ndarray, ktop: np.ndarray,
    kbot: np.ndarray, kfree: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Per column of slabs ``x0:x1``: any OCCUPIED, its highest and lowest k, the lowest FREE k.

    As ``np.argmax`` gives them: ``ktop = nz - 1`` and ``kbot = 0`` in a column without any
    OCCUPIED voxel, ``kfree = nz`` without any FREE voxel.
    """
    nz = state.shape[2]
    for i in range(x0, x1):
        for j in range(state.shape[1]):
            top, bot, free = -1, -1, nz
            for k in range(nz):
                s = state[i, j, k]
                if s == OCCUPIED:
                    if bot < 0:
                        bot = k
                    top = k
                elif s == FREE and free == nz:
                    free = k
            has[i, j] = top >= 0
            ktop[i, j] = top if top >= 0 else nz - 1
            kbot[i, j] = bot if bot >= 0 else 0
            kfree[i, j] = free


@numba.njit(**JIT)
def inside_columns(
    state: np.ndarray, kbot: np.ndarray, x0: int, x1: int, inside: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``integrator.inside_mask`` for slabs ``x0:x1``: a voxel that is not FREE is solid below
    ``kbot`` of its column or where the nearest observed voxel at or above it is OCCUPIED."""
    nz = state.shape[2]
    for i in range(x0, x1):
        for j in range(state.shape[1]):
            above_occ = False  # the nearest observed voxel at or above is OCCUPIED
            kb = kbot[i, j]
            for k in range(nz - 1, -1, -1):
                s = state[i, j, k]
                if s != UNOBSERVED:
                    above_occ = s == OCCUPIED
                inside[i, j, k] = s != FREE and (above_occ or k < kb)


@numba.njit(**JIT)
def signed_from_edt(
    dist: np.ndarray, tile: np.ndarray, cx0: int, cx1: int, cy0: int, cy1: int, lo: int,
    dst: np.ndarray, trunc: float, off_out: float, off_in: float,
) -> None:  # pragma: no cover - compiled
    """Write one tile's core into ``dst``: ``+min(d - off_out, trunc)`` outside,
    ``-min(d - off_in, trunc)`` inside, for the band ``lo:lo + dist.shape[2]`` of ``dist``
    (the tile's distance to the other label), ``+-trunc`` above and below it (float32)."""
    t = np.float32(trunc)
    fo, fi = np.float32(off_out), np.float32(off_in)
    nz = tile.shape[2]
    hi = lo + dist.shape[2]
    for i in range(cx0, cx1):
        for j in range(cy0, cy1):
            for k in range(nz):
                ins = tile[i, j, k]
                v = t
                if lo <= k < hi:
                    v = min(dist[i, j, k - lo] - (fi if ins else fo), t)
                dst[i - cx0, j - cy0, k] = -v if ins else v


@numba.njit(**JIT)
def voxel_sums(
    lin: np.ndarray, hits: np.ndarray, order: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """The distinct voxel ids of ``lin`` (R,) in increasing order, the index of the first
    return in each, the number of returns in each and the sums (float64, in return order,
    from 0.0) of their ``hits`` (R, 3): what ``np.unique(..., return_index=True,
    return_counts=True)`` and ``np.bincount`` gave. ``order`` is a stable argsort of ``lin``."""
    n = lin.shape[0]
    ids = np.empty(n, dtype=lin.dtype)
    first = np.empty(n, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    sums = np.zeros((n, 3), dtype=np.float64)
    m = -1
    for k in range(n):
        i = order[k]
        if m < 0 or lin[i] != ids[m]:
            m += 1
            ids[m] = lin[i]
            first[m] = i  # the stable sort puts the lowest index of a voxel first
        count[m] += 1
        sums[m, 0] += hits[i, 0]
        sums[m, 1] += hits[i, 1]
        sums[m, 2] += hits[i, 2]
    m += 1
    return ids[:m], first[:m], count[:m], sums[:m]


@numba.njit(**JIT)
def voxel_ids(
    points: np.ndarray, org: np.ndarray, res: float, shape: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Linear voxel id (nearest centre, ``GridSpec.index_of``) of each (N, 3) float64 point and
    whether it lies in the grid, as ``integrator._linear_index`` computed them over arrays."""
    n = points.shape[0]
    nx, ny, nz = shape[0], shape[1], shape[2]
    lin = np.empty(n, dtype=np.int64)
    ok = np.empty(n, dtype=np.bool_)
    for i in range(n):
        vx = np.int64(np.floor((points[i, 0] - org[0]) / res + 0.5))
        vy = np.int64(np.floor((points[i, 1] - org[1]) / res + 0.5))
        vz = np.int64(np.floor((points[i, 2] - org[2]) / res + 0.5))
        ok[i] = 0 <= vx < nx and 0 <= vy < ny and 0 <= vz < nz
        lin[i] = (vx * ny + vy) * nz + vz
    return lin, ok
