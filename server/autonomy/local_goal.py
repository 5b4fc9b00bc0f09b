"""Sub-goals for local-only navigation: the most useful observed spot toward the goal.

With only the SLAM local map (paper Table I "Local"), the goal usually lies in unobserved
space, where settling fails. The navigator therefore plans to a sub-goal: a point on a fan
of bearings around the goal direction, as far out as the map is observed around it,
ranked by the remaining straight-line distance to the goal. Frames: G (z up), metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class LocalGoalParams:
    """Sub-goal search.

    Attributes:
        horizon_m: Farthest sub-goal from the rover (m).
        min_distance_m: Nearest sub-goal from the rover (m).
        step_m: Radial step of the candidate fan (m).
        bearing_step_deg: Angular step of the fan either side of the goal bearing (deg).
        max_bearing_deg: Widest bearing offset tried (deg).
        clear_radius_m: Disk around a candidate that must be observed (m).
        min_observed_fraction: Fraction of that disk with an observed surface.
        grid_m: Elevation cell size for the observed test (m); coarser than the map so the
            gaps between LiDAR rings do not count as unobserved.
        max_candidates: How many candidates to hand to the planner, best first.
    """

    horizon_m: float = 6.0
    min_distance_m: float = 1.0
    step_m: float = 0.5
    bearing_step_deg: float = 15.0
    max_bearing_deg: float = 90.0
    clear_radius_m: float = 0.8
    min_observed_fraction: float = 0.7
    max_candidates: int = 4
    grid_m: float = 0.25


def _observed_fraction(heights: np.ndarray, x0: float, y0: float, res: float,
                       pts: np.ndarray, radius_m: float) -> np.ndarray:
    """Fraction of elevation cells within radius_m of each (x, y) that are observed."""
    r = int(math.ceil(radius_m / res))
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    disk = (di * di + dj * dj) * res * res <= radius_m * radius_m
    di, dj = di[disk], dj[disk]
    ci = np.rint((pts[:, 0] - x0) / res).astype(int)
    cj = np.rint((pts[:, 1] - y0) / res).astype(int)
    ii = ci[:, None] + di[None, :]
    jj = cj[:, None] + dj[None, :]
    inside = (ii >= 0) & (ii < heights.shape[0]) & (jj >= 0) & (jj < heights.shape[1])
    vals = np.where(inside, heights[np.clip(ii, 0, heights.shape[0] - 1),
                                    np.clip(jj, 0, heights.shape[1] - 1)], np.nan)
    return np.mean(np.isfinite(vals), axis=1)


def local_subgoals(terrain_map: Any, start: tuple[float, float, float],
                   goal: tuple[float, float], params: LocalGoalParams | None = None
                   ) -> list[tuple[float, float]]:
    """Candidate sub-goals (x, y) in G, best first; the goal itself if it is observed.

    Args:
        terrain_map: The local TerrainMap (None gives no candidates).
        start: Rover (x, y, yaw) in G.
        goal: Final goal (x, y) in G.
        params: Search tuning.
    """
    p = params or LocalGoalParams()
    if terrain_map is None:
        return []
    elev = terrain_map.elevation(max(p.grid_m, float(terrain_map.resolution_m)))
    h, x0, y0, res = elev.heights, elev.x0, elev.y0, elev.resolution_m
    sx, sy = start[0], start[1]
    dx, dy = goal[0] - sx, goal[1] - sy
    dist_goal = math.hypot(dx, dy)
    bearing = math.atan2(dy, dx)
    offsets = [0.0]
    for k in range(1, int(p.max_bearing_deg / p.bearing_step_deg) + 1):
        offsets += [math.radians(k * p.bearing_step_deg), -math.radians(k * p.bearing_step_deg)]
    radii = np.arange(p.min_distance_m, p.horizon_m + 1e-9, p.step_m)
    cands = [(goal[0], goal[1])] if dist_goal <= p.horizon_m else []
    for off in offsets:
        for r in radii:
            if r < dist_goal:
                cands.append((sx + r * math.cos(bearing + off), sy + r * math.sin(bearing + off)))
    if not cands:
        return []
    pts = np.array(cands)
    frac = _observed_fraction(h, x0, y0, res, pts, p.clear_radius_m)
    ok = frac >= p.min_observed_fraction
    if not ok.any():
        return []
    pts = pts[ok]
    remaining = np.hypot(pts[:, 0] - goal[0], pts[:, 1] - goal[1])
    order = np.argsort(remaining, kind="stable")
    out: list[tuple[float, float]] = []
    for i in order:
        c = (float(pts[i, 0]), float(pts[i, 1]))
        # Spread the candidates: skip ones within a step of a better one.
        if all(math.hypot(c[0] - o[0], c[1] - o[1]) >= 1.5 * p.step_m for o in out):
            out.append(c)
        if len(out) >= p.max_candidates:
            break
    return out
