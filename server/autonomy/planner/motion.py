"""Motion validation and mode-weighted cost between two SE(2) states (paper II-C).

A motion from x0 = (x0, y0, yaw0) to x1 = (x1, y1, yaw1) is driven as the path tracker
drives it: turn on the spot at x0 until the rover faces x1 (checked at an angular
resolution), drive the straight line x0 -> x1 (projected onto the surface by settling
poses every ``linear_resolution_m``), then turn on the spot at x1 to yaw1. All poses of
the motion are settled in one batch; the motion is valid when every pose settles, the
mode is allowed, no wheel rises more than ``RoverSpec.conformable_feature_m`` between
two poses or climbs a face taller than the step the rover climbs in its mode
(``RoverSpec.step_climb_*_m``: a rise above it within two wheel diameters that holds a part
steeper than ``RoverSpec.face_slope_deg`` over a wheel radius plus one pose step;
``wheel_climb``), no wheel drives under an overhang (``server.autonomy.hazards``) and no
wheel hub comes closer to the mapped terrain than ``RoverSpec.hub_clearance_m``
(``server.autonomy.hub_clearance``).

With both modes, a pose the locked limbs can drive is driven in active suspension where the
mode weights say it costs less (``driven_modes``; never with the fixed factor, which makes
active suspension 5x dearer everywhere).

Cost: each straight segment's 3-D chassis length weighted by mode (by default 1 passive,
``RoverSpec.active_suspension_cost_weight`` active; with a learned mode-cost model, the
weight of the pose's mode on the terrain class under it, ``energy_model.ModeCostGrid``);
turns on the spot are checked but free. Every weight is >= 1, so Euclidean (x, y) distance
never exceeds the cost: it is an admissible heuristic.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from server.autonomy.energy_model import ModeCostGrid, fixed_cost_grid
from server.autonomy.errors import InvalidInput
from server.autonomy.hazards import OverhangConfig, overhang_steps
from server.autonomy.hub_clearance import hub_offsets_m, hub_touch_reference
from server.autonomy.mode_policy import DEFAULT_SINGLE_MODE, ModePolicy
from server.autonomy.planner import motion_kernel as mk
from server.autonomy.settle import Settler
from server.autonomy.settle_types import MODE_ACTIVE, SettleReason, SettleResult
from server.autonomy.wheel_climb import MAX_LAG, steep_climbs, step_limits_m

_POLICY_CODE = {ModePolicy.BOTH: mk.POLICY_BOTH, ModePolicy.PASSIVE_ONLY: mk.POLICY_PASSIVE,
                ModePolicy.ACTIVE_ONLY: mk.POLICY_ACTIVE}


@dataclass(frozen=True)
class MotionConfig:
    """Discretisation of motion checks.

    Attributes:
        linear_resolution_m: Spacing of settled poses along a straight line (m).
        angular_resolution_rad: Spacing of settled yaws while turning on the spot (rad).
        cache_size: Motions remembered (validity and cost) so planners asking twice pay once.
        batch_poses: Poses settled per batch; a motion longer than this is settled batch by
            batch in driving order and rejected at the first batch holding a failed pose.
    """

    linear_resolution_m: float = 0.05
    angular_resolution_rad: float = 0.10
    cache_size: int = 200_000
    batch_poses: int = 128


@dataclass
class MotionPoses:
    """The discretised poses of one motion, in driving order.

    Attributes:
        x, y, yaw: (K,) pose coordinates (m, m, rad) in G.
        kind: (K,) 0 = turn at x0, 1 = straight, 2 = turn at x1.
    """

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    kind: np.ndarray


@dataclass
class MotionCheck:
    """Outcome of one motion: validity, cost and the settled poses."""

    valid: bool
    cost: float
    poses: MotionPoses
    result: SettleResult
    failure: str = ""


def turn_yaws(yaw_from: float, yaw_to: float, resolution_rad: float) -> np.ndarray:
    """Yaws from ``yaw_from`` to ``yaw_to`` the short way round, both ends included."""
    delta = (yaw_to - yaw_from + math.pi) % (2 * math.pi) - math.pi  # wrap_angle, in floats
    n = max(1, math.ceil(abs(delta) / resolution_rad))
    return yaw_from + delta * np.linspace(0.0, 1.0, n + 1)


class MotionChecker:
    """Validates motions and computes their cost on one map, with a bounded cache.

    Args:
        settler: The map's Settler (its spec gives the footprint and weights).
        modes: 2 to allow active-suspension poses, 1 for one mode only (``single_mode``).
        config: Discretisation settings.
        single_mode: With ``modes=1``: "passive" (active poses are invalid) or "active"
            (every pose is driven, and costed, in active suspension).
        cost_grid: Per-cell cost weight of each mode (a learned model on this map,
            ``energy_model.terrain_features.learned_cost_grid``); None: the spec's fixed active factor.
    """

    def __init__(self, settler: Settler, modes: int = 2, config: MotionConfig | None = None,
                 single_mode: str = DEFAULT_SINGLE_MODE, cost_grid: ModeCostGrid | None = None) -> None:
        self.settler = settler
        self.spec = settler.spec
        self.cost_grid = cost_grid or fixed_cost_grid(self.spec.active_suspension_cost_weight)
        if not (np.isfinite(self.cost_grid.weights).all() and self.cost_grid.weights.min() >= 1.0):
            raise InvalidInput("mode cost weights must be finite and >= 1 (the heuristic is the "
                               "straight-line distance)")
        self.policy = ModePolicy.from_modes(int(modes), single_mode)
        self.config = config or MotionConfig()
        self.overhang = OverhangConfig()
        self._cache: OrderedDict[tuple[float, ...], tuple[bool, float]] = OrderedDict()
        self._full: OrderedDict[tuple[float, ...], MotionCheck] = OrderedDict()
        self.motions_checked = 0
        self._params = self._kernel_params()

    def _kernel_params(self) -> np.ndarray:
        """The motion kernel's parameter vector (``motion_kernel.M_*``)."""
        m = np.zeros(mk.M_COUNT)
        cfg, spec, oh = self.config, self.spec, self.overhang
        m[mk.M_LIN], m[mk.M_ANG] = cfg.linear_resolution_m, cfg.angular_resolution_rad
        m[mk.M_CONFORM] = spec.conformable_feature_m
        m[mk.M_MAX_RUN] = 2.0 * spec.wheel_diameter_m
        m[mk.M_STEEP_RISE] = math.tan(math.radians(spec.face_slope_deg)) * self.steep_run_m
        m[mk.M_STEEP_RUN] = self.steep_run_m
        m[mk.M_STEP_PASSIVE], m[mk.M_STEP_ACTIVE] = spec.step_climb_passive_m, spec.step_climb_active_m
        m[mk.M_ACTIVE_W] = spec.active_suspension_cost_weight
        m[mk.M_POLICY] = _POLICY_CODE[self.policy]
        m[mk.M_OH_MIN_RISE], m[mk.M_OH_PROBES] = oh.min_rise_m, oh.probes
        m[mk.M_OH_MARGIN], m[mk.M_OH_DOWN_COS] = oh.free_margin_m, oh.down_cos
        m[mk.M_MAX_LAG] = MAX_LAG
        m[mk.M_WG_X0], m[mk.M_WG_Y0], m[mk.M_WG_RES] = self.cost_grid.params()
        m[mk.M_HUB_CLEAR], m[mk.M_HUB_R] = spec.hub_clearance_m, spec.hub_radius_m
        m[mk.M_HUB_OFF:mk.M_HUB_OFF + 4 * mk.HUB_PROBES] = hub_offsets_m(spec).reshape(-1)
        return m

    def verdict(self, s0: tuple[float, float, float], s1: tuple[float, float, float]) -> tuple[bool, float, str]:
        """(valid, cost, failure) of a motion by the compiled kernel (``motion_kernel``), not cached.

        The rules and numbers of ``check_reference``, cheapest test first with early exits;
        no poses are kept (``check`` returns them)."""
        ok, cost, code, pose = self.verdict_code(s0, s1)
        if ok:
            return True, cost, ""
        return False, math.inf, failure_text(code, pose)

    def verdict_code(self, s0: tuple[float, float, float],
                     s1: tuple[float, float, float]) -> tuple[bool, float, int, int]:
        """(valid, cost, failure code, failing pose) of ``verdict``: the code is 0 when valid,
        a ``SettleReason`` (1-6) for a pose that does not settle, else a ``motion_kernel.F_*``
        code; the pose is its index in driving order (-1 when none is to blame)."""
        self.motions_checked += 1
        ok, cost, code, pose, settled = mk.motion_verdict(*self.settler.tables.args(), self._params,
                                                 self.cost_grid.weights, float(s0[0]), float(s0[1]), float(s0[2]),
                                                 float(s1[0]), float(s1[1]), float(s1[2]))
        self.settler.settles += int(settled)
        return bool(ok), float(cost), int(code), int(pose)

    def driven_modes(self, mode: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) int8 modes the rover drives settled poses (x, y in G) in: the policy's
        (``ModePolicy.driven``), and with both modes, active suspension where the locked
        limbs could drive the pose but the active weight there is the smaller (a learned
        model can say so; the fixed factor never does)."""
        driven = self.policy.driven(np.asarray(mode))
        if self.policy is ModePolicy.BOTH:
            w = self.cost_grid.at(x, y, np.zeros(driven.shape, int)), \
                self.cost_grid.at(x, y, np.ones(driven.shape, int))
            driven = np.where((driven != MODE_ACTIVE) & (w[1] < w[0]), MODE_ACTIVE, driven).astype(np.int8)
        return driven

    def weights(self, mode: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Cost weight of each pose (x, y in G) in its mode code."""
        return self.cost_grid.at(x, y, np.asarray(mode) == MODE_ACTIVE)

    def discretise(self, s0: tuple[float, float, float], s1: tuple[float, float, float]) -> MotionPoses:
        """Poses of the motion s0 -> s1: turn, straight, turn (see module docstring)."""
        x0, y0, a0 = s0
        x1, y1, a1 = s1
        dist = float(np.hypot(x1 - x0, y1 - y0))
        cfg = self.config
        if dist < 1e-6:
            yaws = turn_yaws(a0, a1, cfg.angular_resolution_rad)
            k = yaws.size
            return MotionPoses(np.full(k, x0), np.full(k, y0), yaws, np.zeros(k, dtype=np.int8))
        heading = float(np.arctan2(y1 - y0, x1 - x0))
        t0 = turn_yaws(a0, heading, cfg.angular_resolution_rad)[:-1]
        n = max(1, int(np.ceil(dist / cfg.linear_resolution_m)))
        f = np.linspace(0.0, 1.0, n + 1)
        t2 = turn_yaws(heading, a1, cfg.angular_resolution_rad)[1:]
        x = np.concatenate([np.full(t0.size, x0), x0 + (x1 - x0) * f, np.full(t2.size, x1)])
        y = np.concatenate([np.full(t0.size, y0), y0 + (y1 - y0) * f, np.full(t2.size, y1)])
        yaw = np.concatenate([t0, np.full(f.size, heading), t2])
        kind = np.concatenate([np.zeros(t0.size), np.ones(f.size), np.full(t2.size, 2)]).astype(np.int8)
        return MotionPoses(x, y, yaw, kind)

    def check_kept(self, s0: tuple[float, float, float], s1: tuple[float, float, float]) -> MotionCheck:
        """Like ``check`` but keeps the last few full results (for assembling the final path)."""
        key = (*s0, *s1)
        hit = self._full.get(key)
        if hit is None:
            hit = self.check(s0, s1)
            self._cache[key] = (hit.valid, hit.cost)
            self._full[key] = hit
            if len(self._full) > 256:
                self._full.popitem(last=False)
        return hit

    def check(self, s0: tuple[float, float, float], s1: tuple[float, float, float]) -> MotionCheck:
        """Settle every pose of the motion (compiled settle) and decide validity and cost (not
        cached); the settled poses are kept for assembling paths."""
        return self._check(s0, s1, self.settler.settle)

    def check_reference(self, s0: tuple[float, float, float], s1: tuple[float, float, float]) -> MotionCheck:
        """The reference check (numpy settle, ``Settler.settle_reference``): what ``verdict``
        and ``check`` are tested against."""
        return self._check(s0, s1, self.settler.settle_reference)

    def _check(self, s0: tuple[float, float, float], s1: tuple[float, float, float],
               settle: Callable[[np.ndarray, np.ndarray, np.ndarray], SettleResult]) -> MotionCheck:
        self.motions_checked += 1
        poses = self.discretise(s0, s1)
        parts: list[SettleResult] = []
        batch = self.config.batch_poses
        for k in range(0, poses.x.size, batch):
            part = settle(poses.x[k:k + batch], poses.y[k:k + batch], poses.yaw[k:k + batch])
            part.mode = self.driven_modes(part.mode, poses.x[k:k + batch], poses.y[k:k + batch])
            parts.append(part)
            if not self.policy.allowed(part.ok, part.mode).all():
                res = SettleResult.concat(parts)
                done = MotionPoses(poses.x[:res.ok.size], poses.y[:res.ok.size],
                                   poses.yaw[:res.ok.size], poses.kind[:res.ok.size])
                if not part.ok.all():
                    bad = int(np.flatnonzero(~res.ok)[0])
                    return MotionCheck(False, np.inf, done, res, f"pose {bad}: {_reason(res, bad)}")
                return MotionCheck(False, np.inf, done, res, "active-suspension pose in a passive-only plan")
        res = parts[0] if len(parts) == 1 else SettleResult.concat(parts)
        c = res.contacts_world
        rise = np.diff(c[..., 2], axis=0)
        if rise.size and rise.max() > self.spec.conformable_feature_m:
            return MotionCheck(False, np.inf, poses, res, "wheel rise above the conformable feature height")
        straight = poses.kind == 1
        if straight.sum() >= 2:
            flags = overhang_steps(self.settler.lookup, c[straight], self.spec.wheel_radius_m, self.overhang)
            if flags.any():
                return MotionCheck(False, np.inf, poses, res, "overhang: a wheel would drive under it")
        # After the overhang test: a lip is also a tall face, and "overhang" is the better reason.
        if self._faces(c, self._step_limits(res.mode)).any():
            return MotionCheck(False, np.inf, poses, res,
                               "a wheel would climb a face taller than the step it can climb")
        if hub_touch_reference(self.settler.lookup, res.wheel_centres_world, res.world_from_rover[:, :3, :3],
                               poses.yaw, res.mode, self.spec) >= 0:
            return MotionCheck(False, np.inf, poses, res, mk.FAILURE_TEXT[mk.F_HUB])
        return MotionCheck(True, self.cost_of(poses, res), poses, res)

    def check_batch(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Validity of M motions at once, by the rules of ``check`` (compiled ``verdict``,
        not cached). Counts M motions checked.

        Args:
            starts: (M, 3) motion starts (x, y, yaw) in G (m, m, rad).
            ends: (M, 3) motion ends.

        Returns:
            (M,) bool validity.
        """
        starts = np.ascontiguousarray(np.asarray(starts, dtype=float).reshape(-1, 3))
        ends = np.ascontiguousarray(np.asarray(ends, dtype=float).reshape(-1, 3))
        if starts.shape != ends.shape:
            raise InvalidInput(f"check_batch: {starts.shape[0]} starts but {ends.shape[0]} ends")
        m = starts.shape[0]
        self.motions_checked += m
        valid = np.zeros(m, dtype=np.bool_)
        cost, code = np.empty(m), np.empty(m, dtype=np.int64)
        self.settler.settles += int(mk.motion_verdicts(*self.settler.tables.args(), self._params,
                                                       self.cost_grid.weights, starts, ends, valid, cost, code))
        return valid

    @property
    def steep_run_m(self) -> float:
        """Travel over which a climb's steepness is judged (m): the settled contact smooths a
        vertical face over one wheel radius, plus one pose step of sampling."""
        return self.spec.wheel_radius_m + self.config.linear_resolution_m

    def _faces(self, contacts: np.ndarray, limits: np.ndarray, same: np.ndarray | None = None) -> np.ndarray:
        """(K,) poses where a wheel starts climbing a face taller than it can (``wheel_climb``):
        a rise above ``limits`` within two wheel diameters that holds a part steeper than
        ``RoverSpec.face_slope_deg`` over ``steep_run_m``."""
        steep_rise = math.tan(math.radians(self.spec.face_slope_deg)) * self.steep_run_m
        return steep_climbs(contacts, limits, 2.0 * self.spec.wheel_diameter_m, same=same,
                            steep_rise_m=steep_rise, steep_run_m=self.steep_run_m)

    def _step_limits(self, mode: np.ndarray) -> np.ndarray:
        """(K,) tallest step a wheel climbs at each pose, in the mode it is driven in (m)."""
        return step_limits_m(mode, self.spec.step_climb_passive_m, self.spec.step_climb_active_m)

    def cost_of(self, poses: MotionPoses, res: SettleResult) -> float:
        """Mode-weighted 3-D chassis length of the straight part of a settled motion (m).

        Segment weight is the mean of its end poses' weights. Turns on the spot are
        validated but cost nothing (the paper minimises weighted path distance).
        """
        w = self.weights(res.mode, poses.x, poses.y)
        p = res.world_from_rover[:, :3, 3]
        drive = (poses.kind[1:] == 1) & (poses.kind[:-1] == 1)
        seg_w = 0.5 * (w[1:] + w[:-1])
        lin = np.linalg.norm(np.diff(p, axis=0), axis=1)
        return float((seg_w * lin)[drive].sum())

    def evaluate(self, s0: tuple[float, float, float], s1: tuple[float, float, float]) -> tuple[bool, float]:
        """(valid, cost) of a motion, from the cache when it was checked before."""
        key = (*s0, *s1)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        valid, cost, _ = self.verdict(s0, s1)
        out = (valid, cost)
        self._cache[key] = out
        if len(self._cache) > self.config.cache_size:
            self._cache.popitem(last=False)
        return out


def _reason(res: SettleResult, i: int) -> str:
    return SettleReason(int(res.reason[i])).label


def failure_text(code: int, pose: int) -> str:
    """The failure message of a kernel code, worded as ``check`` words it."""
    if code in mk.FAILURE_TEXT:
        return mk.FAILURE_TEXT[code]
    return f"pose {pose}: {SettleReason(code).label}"
