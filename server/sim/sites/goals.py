"""Goals at chosen leg lengths on a site's drivable ground.

A generated site suggests one mission (``Site.mission``: a start and 2-4 goals, legs of
10-25 m). A campaign that wants other leg lengths (e.g. the paper's ~11 m per trial) keeps
the site, its start and its terrain and draws new goals from ``Site.drivable_xy``: the
drivable blocks the suggested mission was drawn from, less the ground near fragile patches.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from server.autonomy.errors import InvalidInput
from server.sim.site import FragilePatch, Site
from server.sim.sites.missions import LEG_SPREAD, extend_legs

FRAGILE_CLEARANCE_M = 1.5
"""Goals keep this far (m) beyond a fragile patch's radius, as the suggested goals do."""
SPREAD = LEG_SPREAD
"""A new goal keeps at least SPREAD x leg_min_m (m) from the start and earlier goals."""
ATTEMPTS = 60


def goal_ground(candidates_xy: np.ndarray, fragile: Sequence[FragilePatch]) -> np.ndarray:
    """(N, 2) float32 drivable block centres (G, m) clear of every fragile patch.

    Args:
        candidates_xy: (M, 2) drivable block centres in G (m).
        fragile: The site's fragile patches; a centre within radius + 1.5 m of one is dropped.
    """
    xy = np.asarray(candidates_xy, dtype=np.float64).reshape(-1, 2)
    keep = np.ones(len(xy), dtype=bool)
    for p in fragile:
        keep &= np.hypot(xy[:, 0] - p.x, xy[:, 1] - p.y) >= p.radius_m + FRAGILE_CLEARANCE_M
    return xy[keep].astype(np.float32)


def pick_goals(
    site: Site, rng: np.random.Generator, count: int, leg_min_m: float, leg_max_m: float
) -> tuple[tuple[float, float], ...]:
    """``count`` goals from the site's start, each leg ``leg_min_m``..``leg_max_m`` long.

    Legs are straight-line distances (m) from the start to goal 1, goal 1 to goal 2, ...
    Each goal is a drivable block centre, at least 0.6 x ``leg_min_m`` from the start and
    every earlier goal. The same site, rng state and arguments give the same goals.

    Args:
        site: A generated site (it has ``mission`` and ``drivable_xy``).
        rng: Random generator (seeded by the caller).
        count: Number of goals, >= 1.
        leg_min_m, leg_max_m: Leg length range (m), 0 < min <= max.

    Raises:
        InvalidInput: Bad count or range, a site without a start or drivable ground, or no
            goal set with these legs found (the message says which and what to change).
    """
    if count < 1:
        raise InvalidInput(f"goal count must be >= 1, got {count}")
    if not (0.0 < leg_min_m <= leg_max_m):
        raise InvalidInput(
            f"leg range must satisfy 0 < min <= max, got [{leg_min_m}, {leg_max_m}] m")
    if site.mission is None or site.drivable_xy is None or len(site.drivable_xy) == 0:
        raise InvalidInput(
            f"site {site.site_id} seed {site.seed} has no start or drivable ground to draw "
            "goals from (a loaded mesh?): give explicit goals")
    xy = np.asarray(site.drivable_xy, dtype=np.float64)
    start = np.asarray(site.mission.start[:2], dtype=np.float64)
    for _ in range(ATTEMPTS):
        pts = extend_legs(rng, xy, [start], count, leg_min_m, leg_max_m)
        if len(pts) == count + 1:
            return tuple((round(float(p[0]), 3), round(float(p[1]), 3)) for p in pts[1:])
    raise InvalidInput(
        f"site {site.site_id} seed {site.seed}: found no {count} goal(s) with legs of "
        f"{leg_min_m}-{leg_max_m} m from the start at ({start[0]:.1f}, {start[1]:.1f}) m "
        f"in {ATTEMPTS} attempts: widen the leg range or give explicit goals")
