"""Compiled motion verdicts: ``MotionChecker``'s rules, cheapest test first, exiting early.

``MotionChecker.check_reference`` settles every pose of a motion with numpy, then judges it:
every pose settles and its mode is allowed, no wheel rises more than the conformable feature
between two poses, no straight step drives a wheel under an overhang, no wheel climbs a face
taller than its step (``wheel_climb``). The verdict is the conjunction of these tests, so
their order does not change it. This kernel runs them in order of cost and stops at the first
failure:

1. pass 1, pose by pose in driving order: the wheel traces (``settle_kernel.settle_wheels``),
   ground seen, the plane fit, limb window and tilt, and the mode policy (with both modes, a
   pose the locked limbs can drive is driven in active suspension where its weight there is
   the smaller, ``MotionChecker.driven_modes``): the parts of a settle
   that depend only on the wheels. Most rejected motions stop here or in 2.
2. the rise, overhang and face tests, which read only the wheel contacts and modes, then the
   hub clearance (``hub_touch``: probe spheres on each hub's axis against the ESDF);
3. pass 2, only for motions that passed: the chassis (raise until free, upper limit), which
   is the costly part of a settle, then the mode-weighted cost: each pose's weight is read
   from the (2, nx, ny) grid ``wg`` of its mode at its nearest cell (``ModeCostGrid``; the
   fixed factor is a 1 x 1 grid).

The numbers are those of the reference (the same compiled settle steps, equal to rounding),
so verdicts agree (``tests/autonomy/planner/test_motion_kernel.py``; the 10,000-motion runs are
in docs/benchmarks.md). Frames: G; metres and radians.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from server.autonomy import settle_kernel as sk
from server.autonomy.hub_clearance import HUB_PROBE_FRACTIONS
from server.autonomy.jit import JIT

# Motion parameters (float64 vector ``m``).
M_LIN, M_ANG, M_CONFORM, M_MAX_RUN, M_STEEP_RISE, M_STEEP_RUN = 0, 1, 2, 3, 4, 5
M_STEP_PASSIVE, M_STEP_ACTIVE, M_ACTIVE_W, M_POLICY = 6, 7, 8, 9
M_OH_MIN_RISE, M_OH_PROBES, M_OH_MARGIN, M_OH_DOWN_COS, M_MAX_LAG = 10, 11, 12, 13, 14
M_WG_X0, M_WG_Y0, M_WG_RES = 15, 16, 17
"""Placement of the mode-cost weight grid ``wg`` (``energy_model.ModeCostGrid``)."""
M_HUB_CLEAR, M_HUB_R, M_HUB_OFF = 18, 19, 20
"""The hub test (``hub_clearance``): least clearance (-inf: off), hub radius, then the
``HUB_PROBES`` probe offsets along R's y of wheel w at ``M_HUB_OFF + HUB_PROBES * w + q``."""
HUB_PROBES = len(HUB_PROBE_FRACTIONS)
M_COUNT = M_HUB_OFF + 4 * HUB_PROBES

POLICY_BOTH, POLICY_PASSIVE, POLICY_ACTIVE = 0, 1, 2
"""``M_POLICY`` codes of ``ModePolicy`` BOTH, PASSIVE_ONLY, ACTIVE_ONLY."""

F_ACTIVE_MODE, F_RISE, F_OVERHANG, F_FACE, F_HUB = 100, 101, 102, 103, 104
"""Failure codes beyond the ``SettleReason`` codes (0-6) a failed pose gives."""

FAILURE_TEXT = {
    F_ACTIVE_MODE: "active-suspension pose in a passive-only plan",
    F_RISE: "wheel rise above the conformable feature height",
    F_OVERHANG: "overhang: a wheel would drive under it",
    F_FACE: "a wheel would climb a face taller than the step it can climb",
    F_HUB: "a wheel hub would touch the terrain",
}


@numba.njit(**JIT)
def _linspace(n: int) -> Any:
    """``np.linspace(0, 1, n + 1)`` operation for operation (step, then the exact end)."""
    f = np.empty(n + 1)
    step = 1.0 / n
    for i in range(n + 1):
        f[i] = i * step + 0.0
    f[n] = 1.0
    return f


@numba.njit(**JIT)
def _turn(yaw_from: float, yaw_to: float, res: float) -> Any:
    """``motion.turn_yaws``: yaws the short way round, both ends included."""
    delta = (yaw_to - yaw_from + np.pi) % (2 * np.pi) - np.pi
    n = max(1, int(np.ceil(abs(delta) / res)))
    f = _linspace(n)
    return yaw_from + delta * f


@numba.njit(**JIT)
def discretise(x0: float, y0: float, a0: float, x1: float, y1: float, a1: float,
               lin: float, ang: float) -> tuple[Any, Any, Any, Any]:
    """``MotionChecker.discretise``: (x, y, yaw, kind) in driving order."""
    dist = np.hypot(x1 - x0, y1 - y0)
    if dist < 1e-6:
        yaws = _turn(a0, a1, ang)
        k = yaws.size
        return np.full(k, x0), np.full(k, y0), yaws, np.zeros(k, dtype=np.int8)
    heading = np.arctan2(y1 - y0, x1 - x0)
    t0 = _turn(a0, heading, ang)
    t2 = _turn(heading, a1, ang)
    n = max(1, int(np.ceil(dist / lin)))
    f = _linspace(n)
    k0, k2 = t0.size - 1, t2.size - 1
    size = k0 + n + 1 + k2
    x, y, yaw = np.empty(size), np.empty(size), np.empty(size)
    kind = np.empty(size, dtype=np.int8)
    for i in range(k0):
        x[i], y[i], yaw[i], kind[i] = x0, y0, t0[i], 0
    for i in range(n + 1):
        j = k0 + i
        x[j], y[j], yaw[j], kind[j] = x0 + (x1 - x0) * f[i], y0 + (y1 - y0) * f[i], heading, 1
    for i in range(k2):
        j = k0 + n + 1 + i
        x[j], y[j], yaw[j], kind[j] = x1, y1, t2[i + 1], 2
    return x, y, yaw, kind


@numba.njit(**JIT)
def _under_overhang(sdf: Any, state: Any, shape: Any, strides: Any, p: Any, m: Any,
                    px: float, py: float, pz: float) -> bool:
    """``hazards.under_overhang`` at one point."""
    d = sk.distance(sdf, shape, strides, p, px, py, pz)
    h = p[sk.P_RES] * 0.5
    gx = (sk.distance(sdf, shape, strides, p, px + h, py, pz)
          - sk.distance(sdf, shape, strides, p, px - h, py, pz)) / (2.0 * h)
    gy = (sk.distance(sdf, shape, strides, p, px, py + h, pz)
          - sk.distance(sdf, shape, strides, p, px, py - h, pz)) / (2.0 * h)
    gz = (sk.distance(sdf, shape, strides, p, px, py, pz + h)
          - sk.distance(sdf, shape, strides, p, px, py, pz - h)) / (2.0 * h)
    norm = np.sqrt(gx * gx + gy * gy + gz * gz)
    gzn = gz / max(norm, 1e-9) if norm > 1e-9 else 0.0
    seen = sk.state_at(state, shape, strides, p, px, py, pz) != sk.UNOBS
    return seen and d > m[M_OH_MARGIN] and gzn < -m[M_OH_DOWN_COS]


@numba.njit(**JIT)
def _overhang(sdf: Any, state: Any, shape: Any, strides: Any, undercut: Any, p: Any, m: Any,
              c: Any, kind: Any) -> bool:
    """``hazards.overhang_steps`` over the straight poses: any step under an overhang."""
    res = p[sk.P_RES]
    r = p[sk.P_WHEEL_R]
    probes = int(m[M_OH_PROBES])
    frac = _linspace(probes - 1)
    for k in range(1, kind.size):
        if kind[k] != 1 or kind[k - 1] != 1:
            continue
        for w in range(4):
            zo, zn = c[k - 1, w, 2], c[k, w, 2]
            if not zn - zo > m[M_OH_MIN_RISE]:
                continue
            i = min(max(int(np.rint((c[k, w, 0] - p[sk.P_OX]) / res)), 0), shape[0] - 1)
            j = min(max(int(np.rint((c[k, w, 1] - p[sk.P_OY]) / res)), 0), shape[1] - 1)
            if not undercut[i, j]:
                continue
            z0 = zo + m[M_OH_MARGIN]
            z1 = zn - m[M_OH_MARGIN]
            dx, dy = c[k, w, 0] - c[k - 1, w, 0], c[k, w, 1] - c[k - 1, w, 1]
            nrm = max(np.sqrt(dx * dx + dy * dy), 1e-9)
            dx, dy = dx / nrm, dy / nrm
            for ahead in (0.0, 0.5, 1.0):
                bx = c[k, w, 0] + dx * (ahead * r)
                by = c[k, w, 1] + dy * (ahead * r)
                for q in range(probes):
                    if _under_overhang(sdf, state, shape, strides, p, m, bx, by, z0 + (z1 - z0) * frac[q]):
                        return True
    return False


@numba.njit(**JIT)
def faces(c: Any, limit: Any, max_run: float, steep_rise: float, steep_run: float, max_lag: int) -> int:
    """``wheel_climb.steep_climbs`` of one motion: first offending pose, or -1."""
    k = c.shape[0]
    lags = min(max_lag, k - 1)
    steep = np.zeros((k, 4), dtype=np.bool_)
    for j in range(k):
        for lag in range(1, lags + 1):
            if j + lag >= k:
                break
            cap = min(max(limit[j + lag], limit[j]), steep_rise)
            for w in range(4):
                rise = c[j + lag, w, 2] - c[j, w, 2]
                if rise > cap:
                    dx, dy = c[j + lag, w, 0] - c[j, w, 0], c[j + lag, w, 1] - c[j, w, 1]
                    if np.sqrt(dx * dx + dy * dy) <= steep_run:
                        steep[j, w] = True
    cs = np.zeros((k + 1, 4), dtype=np.int64)
    for j in range(k):
        for w in range(4):
            cs[j + 1, w] = cs[j, w] + steep[j, w]
    for j in range(k):
        for lag in range(1, lags + 1):
            if j + lag >= k:
                break
            cap = max(limit[j + lag], limit[j])
            for w in range(4):
                rise = c[j + lag, w, 2] - c[j, w, 2]
                if rise > cap and cs[j + lag, w] - cs[j, w] > 0:
                    dx, dy = c[j + lag, w, 0] - c[j, w, 0], c[j + lag, w, 1] - c[j, w, 1]
                    if np.sqrt(dx * dx + dy * dy) <= max_run:
                        return j
    return -1


@numba.njit(**JIT)
def hub_touch(sdf: Any, shape: Any, strides: Any, p: Any, m: Any, centres: Any, rot: Any,
              yaw: Any, driven: Any) -> int:
    """``hub_clearance.hub_touch_reference``: the first pose where a hub probe's clearance is
    below ``m[M_HUB_CLEAR]``, or -1."""
    for k in range(centres.shape[0]):
        if driven[k] == 1:  # active suspension levels the chassis: a level axle
            ax, ay, az = -np.sin(yaw[k]), np.cos(yaw[k]), 0.0
        else:
            ax, ay, az = rot[k, 0, 1], rot[k, 1, 1], rot[k, 2, 1]
        for w in range(4):
            for q in range(HUB_PROBES):
                off = m[M_HUB_OFF + HUB_PROBES * w + q]
                d = sk.distance(sdf, shape, strides, p, centres[k, w, 0] + off * ax,
                                centres[k, w, 1] + off * ay, centres[k, w, 2] + off * az)
                if d - m[M_HUB_R] < m[M_HUB_CLEAR]:
                    return k
    return -1


@numba.njit(**JIT)
def _weight(wg: Any, m: Any, mode: int, x: float, y: float) -> float:
    """The cost weight of ``mode`` at (x, y): the nearest cell of ``wg``, clamped."""
    i = int(np.rint((x - m[M_WG_X0]) / m[M_WG_RES]))
    j = int(np.rint((y - m[M_WG_Y0]) / m[M_WG_RES]))
    i = min(max(i, 0), wg.shape[1] - 1)
    j = min(max(j, 0), wg.shape[2] - 1)
    return wg[mode, i, j]


@numba.njit(**JIT)
def motion_verdict(sdf: Any, state: Any, shape: Any, strides: Any, rest: Any, undercut: Any,
                   footprint: Any, u: Any, v: Any, coarse: Any, fine: Any, p: Any, m: Any, wg: Any,
                   x0: float, y0: float, a0: float, x1: float, y1: float, a1: float) -> tuple[bool, float, int, int, int]:
    """(valid, cost, failure code, failing pose, poses settled) of the motion s0 -> s1 (see
    the module docstring).

    Failure codes: a ``SettleReason`` (0 < code < 100) for a pose that does not settle, else
    one of the ``F_*`` codes; 0 when valid."""
    x, y, yaw, kind = discretise(x0, y0, a0, x1, y1, a1, m[M_LIN], m[M_ANG])
    n = x.size
    centres = np.empty((n, 4, 3))
    rot = np.empty((n, 3, 3))
    a = np.empty((n, 4))
    h_start, h_ext = np.empty(n), np.empty(n)
    driven = np.empty(n, dtype=np.int8)
    policy = int(m[M_POLICY])
    r = p[sk.P_WHEEL_R]
    for k in range(n):  # pass 1: the wheels
        code = sk.settle_wheels(sdf, state, shape, strides, rest, footprint, p, x[k], y[k], yaw[k], centres[k])
        cos_tilt, hs, he, spread = sk.settle_frame(u, v, p, x[k], y[k], yaw[k], centres[k], rot[k], a[k])
        if code == sk.R_OK and hs > he:
            code = sk.R_LIMB
        if code == sk.R_OK and cos_tilt < p[sk.P_COS_TILT]:
            code = sk.R_STEEP
        if code != sk.R_OK:
            return False, np.inf, code, k, k + 1
        mode = 1 if spread > p[sk.P_ACTIVE_THR] else 0
        if policy == POLICY_PASSIVE and mode == 1:
            return False, np.inf, F_ACTIVE_MODE, k, k + 1
        driven[k] = 1 if policy == POLICY_ACTIVE else mode
        if policy == POLICY_BOTH and mode == 0 and \
                _weight(wg, m, 1, x[k], y[k]) < _weight(wg, m, 0, x[k], y[k]):
            driven[k] = 1  # both modes can drive it, and active suspension costs less here
        h_start[k], h_ext[k] = hs, he
    c = centres.copy()
    for k in range(n):
        for w in range(4):
            c[k, w, 2] = centres[k, w, 2] - r
    for k in range(1, n):  # the tests on contacts
        for w in range(4):
            if c[k, w, 2] - c[k - 1, w, 2] > m[M_CONFORM]:
                return False, np.inf, F_RISE, k, n
    if _overhang(sdf, state, shape, strides, undercut, p, m, c, kind):
        return False, np.inf, F_OVERHANG, -1, n
    limit = np.empty(n)
    for k in range(n):
        limit[k] = m[M_STEP_ACTIVE] if driven[k] == 1 else m[M_STEP_PASSIVE]
    bad = faces(c, limit, m[M_MAX_RUN], m[M_STEEP_RISE], m[M_STEEP_RUN], int(m[M_MAX_LAG]))
    if bad >= 0:
        return False, np.inf, F_FACE, bad, n
    if m[M_HUB_CLEAR] > -np.inf:
        bad = hub_touch(sdf, shape, strides, p, m, centres, rot, yaw, driven)
        if bad >= 0:
            return False, np.inf, F_HUB, bad, n
    bz = np.empty(n)
    for k in range(n):  # pass 2: the chassis
        hl, ok = sk.raise_until_free(sdf, shape, strides, coarse, fine, p, x[k], y[k], rot[k], h_start[k], h_ext[k])
        if not ok:
            return False, np.inf, sk.R_BODY, k, n
        hi = sk.upper_limit(sdf, shape, strides, coarse, fine, p, x[k], y[k], rot[k], hl, h_ext[k])
        ak = a[k]
        h_nom = ((ak[0] + ak[1] + ak[2] + ak[3]) / 4.0 - p[sk.P_NOMINAL]) / rot[k, 2, 2]
        bz[k] = min(max(h_nom, hl), hi)
    cost = 0.0
    for k in range(1, n):
        if kind[k] == 1 and kind[k - 1] == 1:
            w0 = _weight(wg, m, driven[k - 1], x[k - 1], y[k - 1])
            w1 = _weight(wg, m, driven[k], x[k], y[k])
            dx, dy, dz = x[k] - x[k - 1], y[k] - y[k - 1], bz[k] - bz[k - 1]
            cost += 0.5 * (w1 + w0) * np.sqrt(dx * dx + dy * dy + dz * dz)
    return True, cost, 0, -1, n


@numba.njit(**JIT)
def motion_verdicts(sdf: Any, state: Any, shape: Any, strides: Any, rest: Any, undercut: Any,
                    footprint: Any, u: Any, v: Any, coarse: Any, fine: Any, p: Any, m: Any, wg: Any,
                    starts: Any, ends: Any, valid: Any, cost: Any, code: Any) -> int:
    """``motion_verdict`` of M motions (rows of (M, 3) starts and ends) into the outputs;
    returns the poses settled."""
    settled = 0
    for i in range(starts.shape[0]):
        ok, cst, cd, _, done = motion_verdict(sdf, state, shape, strides, rest, undercut, footprint, u, v,
                                        coarse, fine, p, m, wg, starts[i, 0], starts[i, 1], starts[i, 2],
                                        ends[i, 0], ends[i, 1], ends[i, 2])
        valid[i], cost[i], code[i] = ok, cst, cd
        settled += done
    return settled
