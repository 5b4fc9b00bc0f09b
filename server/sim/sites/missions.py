"""Drivable ground, suggested missions and fragile-crust patches of a site.

Drivability is judged at the rover's footprint scale: the height range (max - min, which
includes slope) of the terrain inside a square window as wide as the wheel footprint
(RoverSpec footprint plus a wheel), on a 0.2 m block grid. Mission points and fragile
patches sit where that range is small, away from overhangs and >= 2 m inside the map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.sim.site import FragilePatch, SiteMission
from server.sim.sites.fields import SiteGrid

# Standard gravity (m/s^2): the analogue site is on Earth (Death Valley, paper IV).
EARTH_GRAVITY_MPS2 = 9.81
MAP_MARGIN_M = 2.0
BLOCK_M = 0.2


@dataclass(frozen=True)
class Drivability:
    """Footprint-scale relief on a block grid.

    Attributes:
        block_m: Block side (m); block (a, b) is centred at ((a + 0.5) block_m, (b + 0.5) block_m).
        relief_m: (na, nb) height range under a rover-sized window centred on each block (m).
        keepout: (na, nb) bool, True near overhangs (never drivable).
    """

    block_m: float
    relief_m: np.ndarray
    keepout: np.ndarray

    def centres_m(self) -> np.ndarray:
        """(na, nb, 2) block centres in G (m)."""
        c = (np.arange(self.relief_m.shape[0]) + 0.5) * self.block_m
        gx, gy = np.meshgrid(c, c, indexing="ij")
        return np.stack([gx, gy], axis=-1)

    def relief_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Relief (m) of the blocks holding (N, 2) points."""
        k = np.clip((np.asarray(xy_m) / self.block_m).astype(np.int64), 0, self.relief_m.shape[0] - 1)
        return self.relief_m[k[:, 0], k[:, 1]]


def footprint_window_m(spec: RoverSpec) -> float:
    """Side of the square window that holds the wheel footprint at any yaw (m)."""
    fp = spec.footprint_array
    along = np.ptp(fp[:, 0]) + 2 * spec.wheel_radius_m
    across = np.ptp(fp[:, 1]) + spec.wheel_width_m
    return float(max(along, across))


def drivability(
    grid: SiteGrid, heights_m: np.ndarray, keepout_nodes: np.ndarray, spec: RoverSpec = DEFAULT_SPEC
) -> Drivability:
    """Footprint-scale relief of a height grid.

    Args:
        grid: Site grid.
        heights_m: (nx, ny) top-surface heights (m).
        keepout_nodes: (nx, ny) bool nodes to keep away from (e.g. under overhangs).
        spec: Rover numbers (footprint, wheel size).
    """
    b = max(1, int(round(BLOCK_M / grid.resolution_m)))
    nb = (grid.n - 1) // b
    h = heights_m[: nb * b, : nb * b].reshape(nb, b, nb, b)
    hi = h.max(axis=(1, 3))
    lo = h.min(axis=(1, 3))
    win = max(1, int(np.ceil(footprint_window_m(spec) / (b * grid.resolution_m))))
    relief = ndimage.maximum_filter(hi, win, mode="nearest") - ndimage.minimum_filter(lo, win, mode="nearest")
    ko = keepout_nodes[: nb * b, : nb * b].reshape(nb, b, nb, b).any(axis=(1, 3))
    ko = ndimage.binary_dilation(ko, iterations=max(1, int(np.ceil(1.5 / (b * grid.resolution_m)))))
    return Drivability(b * grid.resolution_m, relief, ko)


def drivable_candidates(drv: Drivability, size_m: float, max_relief_m: float) -> np.ndarray:
    """(N, 3) [x, y, relief] of drivable blocks >= MAP_MARGIN_M inside the map.

    If fewer than 30 blocks meet ``max_relief_m``, the lowest-relief fifth of the eligible
    blocks is used instead (very rough sites still get a mission on their best ground).
    """
    c = drv.centres_m().reshape(-1, 2)
    r = drv.relief_m.ravel()
    inside = np.all((c >= MAP_MARGIN_M) & (c <= size_m - MAP_MARGIN_M), axis=1) & ~drv.keepout.ravel()
    ok = inside & (r <= max_relief_m)
    if ok.sum() < 30 and inside.any():
        ok = inside & (r <= np.quantile(r[inside], 0.2))
    return np.column_stack([c[ok], r[ok]])


LEG_SPREAD = 0.6
"""A new mission point keeps at least LEG_SPREAD x the shortest leg from every earlier one."""


def extend_legs(rng: np.random.Generator, xy: np.ndarray, pts: list[np.ndarray], count: int,
                leg_min: float, leg_max: float) -> list[np.ndarray]:
    """``pts`` extended by up to ``count`` points of ``xy``, each leg_min..leg_max (m) from
    the last and >= LEG_SPREAD x leg_min from all earlier; stops early where none fits.

    Args:
        rng: Random generator (one ``choice`` per point added).
        xy: (N, 2) candidate points in G (m).
        pts: The points so far (at least the start); a new list is returned.
        count: Points to add.
        leg_min, leg_max: Leg length range (m).
    """
    pts = list(pts)
    for _ in range(count):
        d = np.linalg.norm(xy - pts[-1], axis=1)
        far = np.min(np.stack([np.linalg.norm(xy - p, axis=1) for p in pts]), axis=0)
        ok = np.nonzero((d >= leg_min) & (d <= leg_max) & (far >= LEG_SPREAD * leg_min))[0]
        if ok.size == 0:
            break
        pts.append(xy[int(rng.choice(ok))])
    return pts


def plan_mission(
    rng: np.random.Generator, cand: np.ndarray, size_m: float
) -> SiteMission | None:
    """Pick a start and 2-4 goals among candidates, legs 10-25 m (shorter on small sites).

    Returns:
        The mission, or None if the site is too small for two legs of >= 2 m.
    """
    interior = size_m - 2 * MAP_MARGIN_M
    leg_min = min(10.0, 0.45 * interior)
    leg_max = min(25.0, 1.3 * interior)
    if len(cand) < 3 or leg_min < 2.0:
        return None
    xy = cand[:, :2]
    if len(xy) > 20000:  # plenty of choice; keeps the search cheap on 100 m sites
        xy = xy[np.sort(rng.choice(len(xy), 20000, replace=False))]
    for n_goals in range(int(rng.integers(2, 5)), 1, -1):
        for _ in range(60):
            pts = extend_legs(rng, xy, [xy[int(rng.integers(len(xy)))]], n_goals, leg_min, leg_max)
            if len(pts) == n_goals + 1:
                start, first = pts[0], pts[1]
                yaw = float(np.arctan2(first[1] - start[1], first[0] - start[0]))
                goals = tuple((round(float(p[0]), 3), round(float(p[1]), 3)) for p in pts[1:])
                return SiteMission((round(float(start[0]), 3), round(float(start[1]), 3), round(yaw, 4)), goals)
    return None


def place_fragile(
    rng: np.random.Generator,
    cand: np.ndarray,
    drv: Drivability,
    count: int,
    mission: SiteMission | None,
    max_relief_m: float,
    spec: RoverSpec = DEFAULT_SPEC,
) -> tuple[FragilePatch, ...]:
    """Place ``count`` fragile-crust patches on drivable ground.

    Half are put on the straight mission legs (so a mission meets them), the rest anywhere
    drivable; all keep >= 1.5 m from the start and goals and do not overlap. The break load
    is 0.7-1.3 x the static wheel load, so some break under the rover's weight alone.
    """
    if count <= 0 or len(cand) == 0:
        return ()
    keep_clear = np.zeros((0, 2))
    legs: list[tuple[np.ndarray, np.ndarray]] = []
    if mission is not None:
        pts = [np.array(mission.start[:2])] + [np.array(g) for g in mission.goals]
        keep_clear = np.array(pts)
        legs = list(zip(pts[:-1], pts[1:], strict=False))
    wheel_load_n = spec.total_mass_kg * EARTH_GRAVITY_MPS2 / 4.0
    patches: list[FragilePatch] = []
    centres: list[np.ndarray] = []
    for k in range(count * 20):
        if len(patches) >= count:
            break
        if legs and k % 2 == 0 and len(patches) < (count + 1) // 2:
            a, b = legs[int(rng.integers(len(legs)))]
            c = a + rng.uniform(0.25, 0.75) * (b - a)
            if drv.relief_at(c[None])[0] > max_relief_m:
                continue
        else:
            c = cand[int(rng.integers(len(cand))), :2].copy()
        radius = float(rng.uniform(0.3, 0.7))
        if len(keep_clear) and np.min(np.linalg.norm(keep_clear - c, axis=1)) < 1.5 + radius:
            continue
        if centres and np.min(np.linalg.norm(np.array(centres) - c, axis=1)) < 2.0 * 0.7 + 0.2:
            continue
        centres.append(c)
        patches.append(
            FragilePatch(
                x=round(float(c[0]), 3),
                y=round(float(c[1]), 3),
                radius_m=round(radius, 3),
                break_load_n=round(float(rng.uniform(0.7, 1.3)) * wheel_load_n, 1),
                depth_m=round(float(rng.uniform(0.08, 0.2)), 3),
            )
        )
    return tuple(patches)
