"""Surface state sampling and the state-validity cache (paper II-C, "Planning considerations").

Sampling indexes the map's surface point cloud at random, perturbs the point by a small
random offset (so samples are not stuck on the cloud's discretisation) and draws a yaw
about gravity. Candidates are settled in batches (settling is vectorised); the valid
ones are queued and handed to the planner one by one, and every settled candidate's
verdict goes into the validity cache so the planner's validity check is free for them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.mode_policy import DEFAULT_SINGLE_MODE, ModePolicy
from server.autonomy.settle import Settler
from server.autonomy.settle_types import MODE_ACTIVE


class StateValidity:
    """Valid = settles and the mode is allowed (``ModePolicy``). Cached.

    Args:
        settler: The map's Settler.
        modes: 2 = passive and active suspension; 1 = one mode, ``single_mode``.
        cache_size: Verdicts remembered.
        single_mode: With ``modes=1``: "passive" (active poses are invalid) or "active"
            (every settled pose is valid and driven in active suspension).
    """

    def __init__(self, settler: Settler, modes: int, cache_size: int = 500_000,
                 single_mode: str = DEFAULT_SINGLE_MODE) -> None:
        self.settler = settler
        self.policy = ModePolicy.from_modes(int(modes), single_mode)
        self.cache_size = cache_size
        self._cache: OrderedDict[tuple[float, float, float], bool] = OrderedDict()

    def verdicts(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """(N,) validity of a batch of poses (settles them all, fills the cache)."""
        return self.verdicts_and_modes(x, y, yaw)[0]

    def verdicts_and_modes(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) validity and (N,) "settles in active suspension" of a batch (fills the cache)."""
        res = self.settler.settle(x, y, yaw)
        ok = self.policy.allowed(res.ok, res.mode)
        active = self.policy.driven(res.mode) == MODE_ACTIVE
        for xi, yi, ai, v in zip(x.tolist(), y.tolist(), yaw.tolist(), ok.tolist(), strict=True):
            self.remember((xi, yi, ai), v)
        return ok, active & ok

    def remember(self, key: tuple[float, float, float], valid: bool) -> None:
        self._cache[key] = valid
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)

    def __call__(self, x: float, y: float, yaw: float) -> bool:
        hit = self._cache.get((x, y, yaw))
        if hit is not None:
            return hit
        return bool(self.verdicts(np.array([x]), np.array([y]), np.array([yaw]))[0])


class SurfaceSampler:
    """Draws valid SE(2) states from the surface cloud, in settled batches.

    Args:
        terrain_map: Map with ``surface_points`` (N, 3) in G; if it has none, (x, y) are drawn
            uniformly over the map's extent instead.
        validity: The StateValidity of this planning problem.
        rng: numpy Generator (seeded by the caller).
        perturb_m: Std-dev of the horizontal perturbation of a surface point (m).
        batch: Candidates settled per batch.
        bounds_xy: ((xmin, ymin), (xmax, ymax)) of the state space (m).
        active_keep: Fraction of valid active-suspension samples handed to the planner (the
            rest are dropped, seeded). 1 samples the valid surface uniformly;
            ``1 / active_suspension_cost_weight`` makes the sample density inversely
            proportional to the cost per metre, so the costlier mode does not crowd the
            batches of an informed planner. Active poses stay reachable (never 0).
        keep_xy: Optional filter of the surface points, (x, y) arrays -> bool array: only the
            points it keeps are sampled (the planner passes its stand layer's
            ``near_standable``: no samples where the rover stands at no heading). Every
            sample is still settled, so a filter never makes a state valid.
    """

    def __init__(
        self,
        terrain_map: Any,
        validity: StateValidity,
        rng: np.random.Generator,
        perturb_m: float,
        bounds_xy: tuple[tuple[float, float], tuple[float, float]],
        batch: int = 256,
        active_keep: float = 1.0,
        keep_xy: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        if not 0.0 < active_keep <= 1.0:
            raise InvalidInput(f"active_keep must be in (0, 1], got {active_keep}")
        self.active_keep = float(active_keep)
        self.validity = validity
        self.rng = rng
        self.perturb_m = float(perturb_m)
        self.batch = int(batch)
        (self.xmin, self.ymin), (self.xmax, self.ymax) = bounds_xy
        pts = np.asarray(getattr(terrain_map, "surface_points", np.zeros((0, 3))), dtype=float)
        inside = (
            (pts[:, 0] >= self.xmin) & (pts[:, 0] <= self.xmax)
            & (pts[:, 1] >= self.ymin) & (pts[:, 1] <= self.ymax)
        ) if len(pts) else np.zeros(0, dtype=bool)
        self.points_xy = pts[inside, :2] if len(pts) else np.zeros((0, 2))
        if keep_xy is not None and len(self.points_xy):
            kept = self.points_xy[np.asarray(keep_xy(self.points_xy[:, 0], self.points_xy[:, 1]), dtype=bool)]
            if len(kept):
                self.points_xy = kept
        self._queue: list[tuple[float, float, float]] = []
        self._informed: np.ndarray | None = None  # indices of points_xy in the informed set
        self.states_sampled = 0

    def restrict_to_informed(self, start_xy: tuple[float, float], goal_xy: tuple[float, float],
                             max_cost: float) -> None:
        """Sample only where a path through the point could cost less than ``max_cost``.

        Every motion costs at least its horizontal Euclidean length (the objective's
        admissible heuristic), so a path start -> p -> goal costs at least
        |p - start| + |p - goal|: states outside that ellipse cannot improve a solution
        of cost ``max_cost``. Planners call this after each better solution (informed
        sampling drawn directly from the ellipse, not by rejection over the whole map).
        Queued valid states outside the ellipse are dropped.
        """
        if not np.isfinite(max_cost) or len(self.points_xy) == 0:
            return
        sx, sy = start_xy
        gx, gy = goal_xy
        p = self.points_xy
        d = np.hypot(p[:, 0] - sx, p[:, 1] - sy) + np.hypot(p[:, 0] - gx, p[:, 1] - gy)
        inside = np.flatnonzero(d <= max_cost + 2 * self.perturb_m)
        if inside.size == 0:
            return
        self._informed = inside
        self._queue = [q for q in self._queue
                       if np.hypot(q[0] - sx, q[1] - sy) + np.hypot(q[0] - gx, q[1] - gy) <= max_cost]

    def prepend(self, states: list[tuple[float, float, float]]) -> None:
        """Hand these (already valid) states to the planner before any new sample, in order."""
        self._queue.extend(reversed(states))

    def clear_informed(self) -> None:
        """Sample the whole surface again (a new leg)."""
        self._informed = None
        self._queue = []

    def candidates(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """n raw candidates (x, y, yaw): perturbed surface points and random yaws."""
        if self._informed is not None:
            idx = self._informed[self.rng.integers(0, self._informed.size, size=n)]
            xy = self.points_xy[idx] + self.rng.normal(0.0, self.perturb_m, size=(n, 2))
        elif len(self.points_xy):
            idx = self.rng.integers(0, len(self.points_xy), size=n)
            xy = self.points_xy[idx] + self.rng.normal(0.0, self.perturb_m, size=(n, 2))
        else:
            xy = np.stack([self.rng.uniform(self.xmin, self.xmax, n),
                           self.rng.uniform(self.ymin, self.ymax, n)], axis=1)
        x = np.clip(xy[:, 0], self.xmin, self.xmax)
        y = np.clip(xy[:, 1], self.ymin, self.ymax)
        yaw = self.rng.uniform(-np.pi, np.pi, size=n)
        self.states_sampled += n
        return x, y, yaw

    def next_valid(self, max_batches: int = 50) -> tuple[float, float, float] | None:
        """The next valid sampled state, or None if ``max_batches`` batches held none."""
        for _ in range(max_batches):
            if self._queue:
                return self._queue.pop()
            x, y, yaw = self.candidates(self.batch)
            ok, active = self.validity.verdicts_and_modes(x, y, yaw)
            if self.active_keep < 1.0:
                ok &= ~active | (self.rng.uniform(size=ok.size) < self.active_keep)
            self._queue = list(zip(x[ok].tolist(), y[ok].tolist(), yaw[ok].tolist(), strict=True))
            self._queue.reverse()
        return self._queue.pop() if self._queue else None

    def near(self, x: float, y: float, radius_m: float) -> tuple[float, float, float]:
        """A raw state uniform in a disc of ``radius_m`` about (x, y), random yaw."""
        r = radius_m * np.sqrt(self.rng.uniform())
        a = self.rng.uniform(-np.pi, np.pi)
        self.states_sampled += 1
        return (
            float(np.clip(x + r * np.cos(a), self.xmin, self.xmax)),
            float(np.clip(y + r * np.sin(a), self.ymin, self.ymax)),
            float(self.rng.uniform(-np.pi, np.pi)),
        )

    def gaussian(self, x: float, y: float, std_m: float) -> tuple[float, float, float]:
        """A raw state normally distributed about (x, y), random yaw."""
        dx, dy = self.rng.normal(0.0, std_m, size=2)
        self.states_sampled += 1
        return (
            float(np.clip(x + dx, self.xmin, self.xmax)),
            float(np.clip(y + dy, self.ymin, self.ymax)),
            float(self.rng.uniform(-np.pi, np.pi)),
        )
