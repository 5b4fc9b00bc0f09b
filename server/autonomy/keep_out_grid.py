"""Keep-out pillars on a map's voxel grids: the one definition of what a keep-out does.

A keep-out (``recovery.KeepOut``: centre x, y, radius, top z in G, metres) is a solid
vertical pillar: over the voxels of its window (``keep_out_window``) the signed distance
becomes min(sdf, d) with d = clip(max(rho - radius, z - z_top), -truncation, truncation)
in the grid's dtype (rho: the voxel centre's horizontal distance to the axis), and a voxel
with d < 0 becomes OCCUPIED. Two users, which must agree bit for bit:

- ``recovery.apply_keep_outs``: a copy of the map with the pillars written in (tests, tools);
- the compiled settle's overlay (``settle_kernel``: ``keep_out_params`` appends each pillar
  to the kernel's parameter vector and ``distance`` / ``state_at`` apply it on the fly), with
  the column grids patched locally (``sdf_lookup.patched_column_grids``): a plan sees the keep-outs
  without a copy of the map or a rebuilt lookup.

rho is computed as sqrt(dx * dx + dy * dy) in float64 in both (correctly rounded, so the
compiled and numpy values are equal). Frames: G (z up); metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput

KO_X, KO_Y, KO_R, KO_ZTOP, KO_ILO, KO_IHI, KO_JLO, KO_JHI = range(8)
KO_FIELDS = 8
"""Fields of one pillar record in the kernel's parameter vector (after its ``P_COUNT`` map
and rover numbers): centre, radius, top, then the column window [ilo, ihi) x [jlo, jhi)."""


def check_keep_out(k: Any) -> None:
    """InvalidInput unless the keep-out has finite x, y, z_top and radius_m > 0."""
    if not (k.radius_m > 0 and math.isfinite(k.radius_m) and math.isfinite(k.x)
            and math.isfinite(k.y) and math.isfinite(k.z_top_m)):
        raise InvalidInput(f"keep-out needs finite x, y, z_top_m and radius_m > 0, got {k}")


def keep_out_window(k: Any, origin: np.ndarray, res: float, trunc: float,
                    shape_xy: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Column window [lo, hi) (two (2,) int arrays) a pillar can change; None off the map.

    Outside it the pillar's clipped distance is +truncation, which changes nothing."""
    reach = k.radius_m + trunc
    lo = np.floor((np.array([k.x - reach, k.y - reach]) - origin[:2]) / res).astype(int)
    hi = np.ceil((np.array([k.x + reach, k.y + reach]) - origin[:2]) / res).astype(int) + 1
    lo = np.clip(lo, 0, np.asarray(shape_xy[:2]))
    hi = np.clip(hi, 0, np.asarray(shape_xy[:2]))
    if np.any(hi <= lo):
        return None
    return lo, hi


def pillar_distance(k: Any, origin: np.ndarray, res: float, trunc: float, lo: Sequence[int],
                    hi: Sequence[int], nz: int, dtype: Any) -> np.ndarray:
    """(hi0 - lo0, hi1 - lo1, nz) the pillar's clipped signed distance at the voxel centres."""
    xs = origin[0] + res * np.arange(lo[0], hi[0])
    ys = origin[1] + res * np.arange(lo[1], hi[1])
    zs = origin[2] + res * np.arange(nz)
    dx = xs[:, None] - k.x
    dy = ys[None, :] - k.y
    rho = np.sqrt(dx * dx + dy * dy)[:, :, None]
    d = np.maximum(rho - k.radius_m, zs[None, None, :] - k.z_top_m)
    return np.clip(d, -trunc, trunc).astype(dtype)


def write_pillars(sdf: np.ndarray | None, state: np.ndarray, i0: int, j0: int,
                  keep_outs: Sequence[Any], origin: np.ndarray, res: float, trunc: float,
                  shape_xy: Any, occupied: int) -> None:
    """Write the pillars into a block of the grids in place.

    Args:
        sdf: (bx, by, nz) block of the signed distance (or None: the state only).
        state: (bx, by, nz) block of the voxel states, the same block.
        i0, j0: Map column of the block's (0, 0).
        keep_outs: The pillars.
        origin, res, trunc, shape_xy: The map's grid (origin (3,), m; the whole map's shape).
        occupied: The OCCUPIED state code.
    """
    bx, by, nz = state.shape
    for k in keep_outs:
        check_keep_out(k)
        win = keep_out_window(k, origin, res, trunc, shape_xy)
        if win is None:
            continue
        lo = np.maximum(win[0], [i0, j0])
        hi = np.minimum(win[1], [i0 + bx, j0 + by])
        if np.any(hi <= lo):
            continue
        d = pillar_distance(k, origin, res, trunc, lo, hi, nz,
                            np.float32 if sdf is None else sdf.dtype)
        a0, a1, b0, b1 = lo[0] - i0, hi[0] - i0, lo[1] - j0, hi[1] - j0
        if sdf is not None:
            block = sdf[a0:a1, b0:b1, :]
            np.minimum(block, d, out=block)
        sblock = state[a0:a1, b0:b1, :]
        sblock[d < 0] = occupied


def keep_out_params(p: np.ndarray, keep_outs: Sequence[Any], origin: np.ndarray, res: float,
                    trunc: float, shape_xy: Any) -> np.ndarray:
    """The kernel parameter vector ``p`` with one record per pillar on the map appended."""
    rows = []
    for k in keep_outs:
        check_keep_out(k)
        win = keep_out_window(k, origin, res, trunc, shape_xy)
        if win is None:
            continue
        (ilo, jlo), (ihi, jhi) = win
        rows.append([k.x, k.y, k.radius_m, k.z_top_m, ilo, ihi, jlo, jhi])
    if not rows:
        return p
    return np.concatenate([p, np.asarray(rows, dtype=float).ravel()])


def changed_columns(keep_outs: Sequence[Any], origin: np.ndarray, res: float, trunc: float,
                    shape_xy: Any, grow: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each pillar's column window grown by ``grow`` columns, clipped to the map."""
    out = []
    for k in keep_outs:
        check_keep_out(k)
        win = keep_out_window(k, origin, res, trunc, shape_xy)
        if win is not None:
            out.append((np.maximum(win[0] - grow, 0), np.minimum(win[1] + grow, np.asarray(shape_xy[:2]))))
    return out


def settle_reach_m(settler: Any) -> float:
    """Farthest horizontal distance (m) from a pose's (x, y) at which a ``Settler``'s settle
    reads the grids: the wheels' traces and ground-seen blocks, the chassis spheres (at any
    tilt), plus two voxels for the trilinear corners and rounding."""
    res = float(settler.lookup.resolution_m)
    fp = settler.footprint
    wheels = float(np.hypot(fp[:, 0], fp[:, 1]).max()) + float(settler.spec.wheel_radius_m) \
        + settler.config.ground_seen_radius_vox * res
    body = max(float(np.linalg.norm(settler.body_centres, axis=1).max()) + float(settler.body_radius),
               float(np.linalg.norm(settler.coarse_centres, axis=1).max()) + float(settler.coarse_radius))
    return max(wheels, body) + 2 * res


def keep_out_zone(settler: Any, x: np.ndarray, y: np.ndarray, extra_m: float = 0.0) -> np.ndarray:
    """(N,) bool: points (G, m) whose settle a keep-out Settler's pillars may change.

    A pose is outside the zone when every grid value it reads (``settle_reach_m`` + extra_m
    around it) lies outside each pillar's window grown by the column filters: its settle on
    the map with the pillars equals the one without. ``extra_m`` widens the reach (e.g. by
    a motion's overhang probes)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    out = np.zeros(x.shape, dtype=bool)
    if not settler.keep_outs:
        return out
    lk = settler.lookup
    reach = settle_reach_m(settler) + float(extra_m)
    for lo, hi in changed_columns(settler.keep_outs, lk.origin, lk.resolution_m, lk.truncation_m,
                                  lk.shape[:2], grow=lk.column_filter_cells):
        x0, y0 = lk.origin[:2] + (lo - 0.5) * lk.resolution_m - reach
        x1, y1 = lk.origin[:2] + (hi - 0.5) * lk.resolution_m + reach
        out |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return out
