"""Compiled (numba) settling of single poses: the same steps and numbers as ``Settler.settle_reference``.

``settle.py`` describes the procedure; this module runs it pose by pose in compiled loops
instead of over numpy arrays, so a batch of 20 poses costs microseconds of call overhead
instead of milliseconds. Each function mirrors one numpy step, operation for operation and in
the same precision (the ESDF is interpolated in float32 like ``SdfLookup.distance``), so its
results equal the reference's to rounding (tests/autonomy/test_settle_kernel.py). The motion
checker's compiled kernel (``planner/motion_kernel.py``) calls these functions per pose.

Tables (``KernelTables``) are flat copies of one map's grids plus a float64 parameter vector
``p`` indexed by the ``P_*`` constants below (map geometry, wheel and limb numbers, settle
settings), optionally followed by keep-out pillar records (``keep_out_grid``), which
``distance`` and ``state_at`` write into the grid values they read. Frames: G (map, z up), R (rover); metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from server.autonomy.jit import JIT
from server.autonomy.keep_out_grid import (
    KO_FIELDS,
    KO_IHI,
    KO_ILO,
    KO_JHI,
    KO_JLO,
    KO_R,
    KO_X,
    KO_Y,
    KO_ZTOP,
)

P_RES, P_OX, P_OY, P_OZ = 0, 1, 2, 3
P_BMIN_X, P_BMIN_Y, P_BMIN_Z, P_BMAX_X, P_BMAX_Y = 4, 5, 6, 7, 8
P_TRUNC, P_WHEEL_R, P_TOL, P_MIN_STEP, P_MAX_TRACE = 9, 10, 11, 12, 13
P_BODY_MIN_STEP, P_MAX_BODY, P_UPPER_STEP, P_SEEN_VOX = 14, 15, 16, 17
P_RETRACT, P_EXTEND, P_NOMINAL, P_COS_TILT, P_ACTIVE_THR = 18, 19, 20, 21, 22
P_COARSE_R, P_BODY_R, P_U2, P_V2 = 23, 24, 25, 26
P_COUNT = 27

R_OK, R_UNOBSERVED, R_LIMB, R_BODY, R_OVERHANG, R_STEEP, R_OUTSIDE = 0, 1, 2, 3, 4, 5, 6
"""``SettleReason`` codes (kept equal to settle_types.SettleReason by a test)."""

OCC = 2
UNOBS = 0


@dataclass(frozen=True)
class KernelTables:
    """One map's grids and the rover's numbers as the compiled settle reads them."""

    sdf: np.ndarray  # (nx*ny*nz,) float32 signed distance, C order
    state: np.ndarray  # (nx*ny*nz,) uint8 voxel state
    shape: np.ndarray  # (3,) int64
    strides: np.ndarray  # (3,) int64 flat strides
    rest: np.ndarray  # (nx, ny) float64 wheel-sphere resting height estimate (NaN: none)
    undercut: np.ndarray  # (nx, ny) bool columns that may hide an undercut
    footprint: np.ndarray  # (4, 2) wheel positions in R
    u: np.ndarray  # (4,) footprint x minus its mean
    v: np.ndarray  # (4,) footprint y minus its mean
    coarse: np.ndarray  # (Mc, 3) coarse chassis spheres in R
    fine: np.ndarray  # (Mf, 3) fine chassis spheres in R
    p: np.ndarray  # (P_COUNT,) float64 parameters

    def args(self) -> tuple[Any, ...]:
        """The tables in the order the kernels take them."""
        return (self.sdf, self.state, self.shape, self.strides, self.rest, self.undercut,
                self.footprint, self.u, self.v, self.coarse, self.fine, self.p)


def build_tables(settler: Any) -> KernelTables:
    """The ``KernelTables`` of a ``Settler`` (its lookup, spec and config)."""
    lk, spec, cfg = settler.lookup, settler.spec, settler.config
    p = np.zeros(P_COUNT)
    p[P_RES] = lk.resolution_m
    p[P_OX:P_OZ + 1] = lk.origin
    p[P_BMIN_X:P_BMIN_Z + 1] = lk.bounds_min
    p[P_BMAX_X], p[P_BMAX_Y] = lk.bounds_max[0], lk.bounds_max[1]
    p[P_TRUNC] = lk.truncation_m
    p[P_WHEEL_R] = spec.wheel_radius_m
    p[P_TOL], p[P_MIN_STEP], p[P_MAX_TRACE] = cfg.contact_tol_m, cfg.min_step_m, cfg.max_trace_steps
    p[P_BODY_MIN_STEP], p[P_MAX_BODY] = cfg.body_min_step_m, cfg.max_body_steps
    p[P_UPPER_STEP], p[P_SEEN_VOX] = cfg.upper_step_m, cfg.ground_seen_radius_vox
    p[P_RETRACT] = spec.contact_z_min_retraction_m
    p[P_EXTEND] = spec.contact_z_max_extension_m
    p[P_NOMINAL] = spec.contact_z_nominal_m
    p[P_COS_TILT] = np.cos(spec.planning_max_tilt_rad)
    p[P_ACTIVE_THR] = spec.active_suspension_threshold_m
    p[P_COARSE_R], p[P_BODY_R] = settler.coarse_radius, settler.body_radius
    p[P_U2], p[P_V2] = settler._u2, settler._v2
    return KernelTables(
        sdf=lk._sdf_flat, state=lk._state_flat, shape=lk.shape.astype(np.int64),
        strides=lk._strides.astype(np.int64), rest=np.ascontiguousarray(lk.sphere_rest_z, dtype=float),
        undercut=np.ascontiguousarray(lk.undercut_xy, dtype=np.bool_),
        footprint=np.ascontiguousarray(settler.footprint, dtype=float),
        u=np.ascontiguousarray(settler._u, dtype=float), v=np.ascontiguousarray(settler._v, dtype=float),
        coarse=np.ascontiguousarray(settler.coarse_centres, dtype=float),
        fine=np.ascontiguousarray(settler.body_centres, dtype=float), p=p)


@numba.njit(**JIT)
def distance(sdf: Any, shape: Any, strides: Any, p: Any, px: float, py: float, pz: float) -> float:
    """Trilinear signed distance (m) at one point, as ``SdfLookup.distance``."""
    inv = 1.0 / p[P_RES]
    gx = (px - p[P_OX]) * inv
    gy = (py - p[P_OY]) * inv
    gz = (pz - p[P_OZ]) * inv
    if not (np.isfinite(gx) and np.isfinite(gy) and np.isfinite(gz)):
        return p[P_TRUNC]
    if gx < 0.0 or gy < 0.0 or gz < 0.0:
        return p[P_TRUNC]
    ix, iy, iz = int(gx), int(gy), int(gz)
    if ix > shape[0] - 2 or iy > shape[1] - 2 or iz > shape[2] - 2:
        return p[P_TRUNC]
    one = np.float32(1.0)
    fx, fy, fz = np.float32(gx - ix), np.float32(gy - iy), np.float32(gz - iz)
    sx, sy = strides[0], strides[1]
    b = ix * sx + iy * sy + iz
    if p.shape[0] > P_COUNT and _keep_out_near(p, ix, iy):
        v000 = _keep_out_sdf(p, sdf[b], ix, iy, iz)
        v001 = _keep_out_sdf(p, sdf[b + 1], ix, iy, iz + 1)
        v010 = _keep_out_sdf(p, sdf[b + sy], ix, iy + 1, iz)
        v011 = _keep_out_sdf(p, sdf[b + sy + 1], ix, iy + 1, iz + 1)
        v100 = _keep_out_sdf(p, sdf[b + sx], ix + 1, iy, iz)
        v101 = _keep_out_sdf(p, sdf[b + sx + 1], ix + 1, iy, iz + 1)
        v110 = _keep_out_sdf(p, sdf[b + sx + sy], ix + 1, iy + 1, iz)
        v111 = _keep_out_sdf(p, sdf[b + sx + sy + 1], ix + 1, iy + 1, iz + 1)
        c00 = v000 * (one - fx) + v100 * fx
        c01 = v001 * (one - fx) + v101 * fx
        c10 = v010 * (one - fx) + v110 * fx
        c11 = v011 * (one - fx) + v111 * fx
    else:
        c00 = sdf[b] * (one - fx) + sdf[b + sx] * fx
        c01 = sdf[b + 1] * (one - fx) + sdf[b + sx + 1] * fx
        c10 = sdf[b + sy] * (one - fx) + sdf[b + sx + sy] * fx
        c11 = sdf[b + sy + 1] * (one - fx) + sdf[b + sx + sy + 1] * fx
    c0 = c00 * (one - fy) + c10 * fy
    c1 = c01 * (one - fy) + c11 * fy
    return float(c0 * (one - fz) + c1 * fz)


@numba.njit(**JIT)
def state_at(state: Any, shape: Any, strides: Any, p: Any, px: float, py: float, pz: float) -> int:
    """Nearest-voxel state at one point (UNOBSERVED outside), as ``SdfLookup.state``."""
    res = p[P_RES]
    gx = np.rint((px - p[P_OX]) / res)
    gy = np.rint((py - p[P_OY]) / res)
    gz = np.rint((pz - p[P_OZ]) / res)
    if not (np.isfinite(gx) and np.isfinite(gy) and np.isfinite(gz)):
        return UNOBS
    ix, iy, iz = int(gx), int(gy), int(gz)
    if ix < 0 or iy < 0 or iz < 0 or ix >= shape[0] or iy >= shape[1] or iz >= shape[2]:
        return UNOBS
    st = int(state[ix * strides[0] + iy * strides[1] + iz])
    if st != OCC and p.shape[0] > P_COUNT and _keep_out_near(p, ix, iy) \
            and _keep_out_sdf(p, np.float32(1.0), ix, iy, iz) < np.float32(0.0):
        return OCC
    return st


@numba.njit(**JIT)
def _keep_out_near(p: Any, ix: int, iy: int) -> bool:
    """True when a keep-out pillar's column window (``keep_out_grid``) holds a column of the
    2 x 2 block from (ix, iy)."""
    for o in range(P_COUNT, p.shape[0], KO_FIELDS):
        if p[o + KO_ILO] <= ix + 1 and ix < p[o + KO_IHI] and p[o + KO_JLO] <= iy + 1 and iy < p[o + KO_JHI]:
            return True
    return False


@numba.njit(**JIT)
def _keep_out_sdf(p: Any, v: Any, ix: int, iy: int, iz: int) -> Any:
    """Voxel (ix, iy, iz)'s float32 distance ``v`` with every keep-out pillar written in, as
    ``keep_out_grid.write_pillars`` writes it (min with the clipped pillar distance)."""
    res, trunc = p[P_RES], p[P_TRUNC]
    for o in range(P_COUNT, p.shape[0], KO_FIELDS):
        if ix < p[o + KO_ILO] or ix >= p[o + KO_IHI] or iy < p[o + KO_JLO] or iy >= p[o + KO_JHI]:
            continue
        dx = (p[P_OX] + res * ix) - p[o + KO_X]
        dy = (p[P_OY] + res * iy) - p[o + KO_Y]
        rho = np.sqrt(dx * dx + dy * dy)
        d = max(rho - p[o + KO_R], (p[P_OZ] + res * iz) - p[o + KO_ZTOP])
        d = min(max(d, -trunc), trunc)
        df = np.float32(d)
        if df < v:
            v = df
    return v


@numba.njit(**JIT)
def trace_wheel(sdf: Any, shape: Any, strides: Any, rest: Any, p: Any, wx: float, wy: float) -> tuple[float, bool]:
    """Sphere-trace one wheel at (wx, wy) to contact: (centre z, found), as ``_trace_wheels``."""
    res = p[P_RES]
    i = int(np.rint((wx - p[P_OX]) / res))
    j = int(np.rint((wy - p[P_OY]) / res))
    if i < 0 or j < 0 or i >= shape[0] or j >= shape[1]:
        return np.nan, False
    z = rest[i, j]
    if np.isnan(z):
        return z, False
    r, tol, min_step = p[P_WHEEL_R], p[P_TOL], p[P_MIN_STEP]
    floor_z = p[P_BMIN_Z]
    prev_gap, prev_z = np.nan, np.nan
    for _ in range(int(p[P_MAX_TRACE])):
        gap = distance(sdf, shape, strides, p, wx, wy, z) - r
        if abs(gap) <= tol:
            return z, True
        ratio = (gap - prev_gap) / (z - prev_z)
        ratio = min(max(ratio, 0.25), 1.0) if np.isfinite(ratio) else 1.0
        step = gap / ratio
        if gap > 0:
            step = max(step, min_step)
        prev_gap, prev_z = gap, z
        z = z - step
        if not z > floor_z:
            break
    return z, False


@numba.njit(**JIT)
def ground_seen(state: Any, shape: Any, strides: Any, p: Any, cx: float, cy: float, cz: float) -> bool:
    """The ground at a wheel contact was observed (``Settler._ground_seen``, block look-up)."""
    res = p[P_RES]
    if state_at(state, shape, strides, p, cx, cy, cz) == OCC:
        return True
    if state_at(state, shape, strides, p, cx, cy, cz - res) == OCC:
        return True
    k = int(p[P_SEEN_VOX])
    for a in range(-k, k + 1):
        for b in range(-k, k + 1):
            for c in range(-k, k + 1):
                if state_at(state, shape, strides, p, cx + a * res, cy + b * res, cz + c * res) == OCC:
                    return True
    return False


@numba.njit(**JIT)
def _cover_clearance(sdf: Any, shape: Any, strides: Any, p: Any, centres: Any, radius: float,
                     x: float, y: float, rot: Any, h: float) -> float:
    """Smallest ESDF clearance (m) of spheres at ``centres`` (M, 3) in R, R at (x, y, h)."""
    best = np.inf
    for m in range(centres.shape[0]):
        cx, cy, cz = centres[m, 0], centres[m, 1], centres[m, 2]
        px = cx * rot[0, 0] + cy * rot[0, 1] + cz * rot[0, 2] + x
        py = cx * rot[1, 0] + cy * rot[1, 1] + cz * rot[1, 2] + y
        pz = cx * rot[2, 0] + cy * rot[2, 1] + cz * rot[2, 2] + h
        best = min(best, distance(sdf, shape, strides, p, px, py, pz) - radius)
    return best


@numba.njit(**JIT)
def body_clearance(sdf: Any, shape: Any, strides: Any, coarse: Any, fine: Any, p: Any,
                   x: float, y: float, rot: Any, h: float) -> float:
    """Smallest chassis sphere clearance (m) at body height h, as ``Settler.body_clearance``:
    the two coarse spheres, then the fine cover where they are not clear."""
    best = _cover_clearance(sdf, shape, strides, p, coarse, p[P_COARSE_R], x, y, rot, h)
    if best >= 0.0:
        return best
    return _cover_clearance(sdf, shape, strides, p, fine, p[P_BODY_R], x, y, rot, h)


@numba.njit(**JIT)
def settle_wheels(sdf: Any, state: Any, shape: Any, strides: Any, rest: Any, footprint: Any, p: Any,
                  x: float, y: float, yaw: float, centres: Any) -> int:
    """Steps 1 of settling for one pose: wheel centres into ``centres`` (4, 3); reason code.

    Poses outside the map keep NaN centre heights (OUTSIDE_MAP); a wheel without an observed
    contact gives UNOBSERVED (its centre height is the trace's last one)."""
    c, s = np.cos(yaw), np.sin(yaw)
    inside = p[P_BMIN_X] <= x <= p[P_BMAX_X] and p[P_BMIN_Y] <= y <= p[P_BMAX_Y]
    for w in range(4):
        fx, fy = footprint[w, 0], footprint[w, 1]
        wx = x + c * fx - s * fy
        wy = y + s * fx + c * fy
        centres[w, 0], centres[w, 1], centres[w, 2] = wx, wy, np.nan
        if not (p[P_BMIN_X] <= wx <= p[P_BMAX_X] and p[P_BMIN_Y] <= wy <= p[P_BMAX_Y]):
            inside = False
    if not inside:
        return R_OUTSIDE
    r = p[P_WHEEL_R]
    reason = R_OK
    for w in range(4):
        z, found = trace_wheel(sdf, shape, strides, rest, p, centres[w, 0], centres[w, 1])
        centres[w, 2] = z
        if reason == R_OK and not (found and ground_seen(state, shape, strides, p, centres[w, 0],
                                                         centres[w, 1], z - r)):
            reason = R_UNOBSERVED
    return reason


@numba.njit(**JIT)
def settle_frame(u: Any, v: Any, p: Any, x: float, y: float, yaw: float, centres: Any,
                 rot: Any, a: Any) -> tuple[float, float, float, float]:
    """Steps 2-3 (plane fit, limb window) of one pose from its wheel centres.

    Fills ``rot`` (3, 3) world_from_rover rotation and ``a`` (4,) contact z in R at body
    height 0; returns (cos tilt, h_start, h_ext, contact spread)."""
    r = p[P_WHEEL_R]
    z0, z1, z2, z3 = centres[0, 2] - r, centres[1, 2] - r, centres[2, 2] - r, centres[3, 2] - r
    slope_x = (z0 * u[0] + z1 * u[1] + z2 * u[2] + z3 * u[3]) / p[P_U2]
    slope_y = (z0 * v[0] + z1 * v[1] + z2 * v[2] + z3 * v[3]) / p[P_V2]
    pitch = -np.arctan(slope_x)
    roll = np.arctan(slope_y / np.sqrt(1.0 + slope_x * slope_x))
    cos_tilt = 1.0 / np.sqrt(1.0 + slope_x * slope_x + slope_y * slope_y)
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rot[0, 0] = cy * cp
    rot[0, 1] = cy * sp * sr - sy * cr
    rot[0, 2] = cy * sp * cr + sy * sr
    rot[1, 0] = sy * cp
    rot[1, 1] = sy * sp * sr + cy * cr
    rot[1, 2] = sy * sp * cr - cy * sr
    rot[2, 0] = -sp
    rot[2, 1] = cp * sr
    rot[2, 2] = cp * cr
    amax, amin = -np.inf, np.inf
    zmax, zmin = -np.inf, np.inf
    nan = False
    for w in range(4):
        cz = centres[w, 2] - r
        a[w] = rot[0, 2] * (centres[w, 0] - x) + rot[1, 2] * (centres[w, 1] - y) + rot[2, 2] * (cz - 0.0)
        if np.isnan(a[w]) or np.isnan(cz):
            nan = True
        amax, amin = max(amax, a[w]), min(amin, a[w])
        zmax, zmin = max(zmax, cz), min(zmin, cz)
    r22 = rot[2, 2]
    if nan:
        return cos_tilt, np.nan, np.nan, np.nan
    return cos_tilt, (amax - p[P_RETRACT]) / r22, (amin - p[P_EXTEND]) / r22, zmax - zmin


@numba.njit(**JIT)
def raise_until_free(sdf: Any, shape: Any, strides: Any, coarse: Any, fine: Any, p: Any,
                     x: float, y: float, rot: Any, h0: float, h_ext: float) -> tuple[float, bool]:
    """Lowest collision-free body height from h0 (``Settler._raise_until_free``): (h_min, ok)."""
    h = h0
    free = False
    for _ in range(int(p[P_MAX_BODY])):
        clear = body_clearance(sdf, shape, strides, coarse, fine, p, x, y, rot, h)
        if clear >= 0.0:
            free = True
            break
        h += max(-clear, p[P_BODY_MIN_STEP])
        if not h <= h_ext:
            break
    return h, free and h <= h_ext


@numba.njit(**JIT)
def upper_limit(sdf: Any, shape: Any, strides: Any, coarse: Any, fine: Any, p: Any,
                x: float, y: float, rot: Any, h_min: float, h_ext: float) -> float:
    """Highest safe body height (``Settler._upper_limit``)."""
    if body_clearance(sdf, shape, strides, coarse, fine, p, x, y, rot, h_ext) >= 0.0:
        return h_ext
    h = h_min
    while True:
        nxt = min(h + p[P_UPPER_STEP], h_ext)
        clear = body_clearance(sdf, shape, strides, coarse, fine, p, x, y, rot, nxt)
        if clear >= 0.0:
            h = nxt
        if clear < 0.0 or nxt >= h_ext:
            return h


@numba.njit(**JIT)
def settle_batch(sdf: Any, state: Any, shape: Any, strides: Any, rest: Any, undercut: Any,
                 footprint: Any, u: Any, v: Any, coarse: Any, fine: Any, p: Any,
                 x: Any, y: Any, yaw: Any, reason: Any, world: Any, centres: Any,
                 h_min: Any, h_max: Any, mode: Any, spread: Any) -> None:
    """Settle N poses into the output arrays (the fields of ``SettleResult``)."""
    a = np.empty(4)
    for n in range(x.shape[0]):
        code = settle_wheels(sdf, state, shape, strides, rest, footprint, p, x[n], y[n], yaw[n], centres[n])
        rot = world[n, :3, :3]
        cos_tilt, h_start, h_ext, spr = settle_frame(u, v, p, x[n], y[n], yaw[n], centres[n], rot, a)
        if code == R_OK and h_start > h_ext:
            code = R_LIMB
        if code == R_OK and cos_tilt < p[P_COS_TILT]:
            code = R_STEEP
        lo, hi = np.nan, np.nan
        if code == R_OK:
            hl, ok = raise_until_free(sdf, shape, strides, coarse, fine, p, x[n], y[n], rot, h_start, h_ext)
            if ok:
                lo = hl
                hi = upper_limit(sdf, shape, strides, coarse, fine, p, x[n], y[n], rot, hl, h_ext)
            else:
                code = R_BODY
        rr = rot[2, 2]
        h_nom = ((a[0] + a[1] + a[2] + a[3]) / 4.0 - p[P_NOMINAL]) / rr
        if code == R_OK:
            h_nom = min(max(h_nom, lo), hi)
        world[n, 0, 3], world[n, 1, 3], world[n, 2, 3], world[n, 3, 3] = x[n], y[n], h_nom, 1.0
        reason[n] = code
        h_min[n], h_max[n] = lo, hi
        spread[n] = spr
        mode[n] = 1 if spr > p[P_ACTIVE_THR] else 0


def is_compiled() -> bool:
    """True once ``settle_batch`` has a compiled signature (for diagnostics)."""
    return bool(settle_batch.signatures)


