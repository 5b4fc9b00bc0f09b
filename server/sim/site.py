"""A terrain site: triangle mesh (heightfield plus 3-D overhangs) and its metadata.

World frame G: z up, the site spans x, y in [0, size_m]. Units are metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class FragilePatch:
    """A patch of crust that collapses under a wheel load (paper V, Fig. 6b).

    Attributes:
        x, y: Centre in G (m).
        radius_m: Patch radius (m).
        break_load_n: Vertical wheel load that breaks it (N).
        depth_m: How far the wheel drops once it breaks (m).
    """

    x: float
    y: float
    radius_m: float
    break_load_n: float
    depth_m: float


@dataclass(frozen=True)
class SiteMission:
    """A suggested start (x, y, yaw in rad) and goals ((x, y), 2-4 of them, 10-25 m apart)."""

    start: tuple[float, float, float]
    goals: tuple[tuple[float, float], ...]


@dataclass
class Site:
    """A generated (or loaded) terrain site.

    Attributes:
        site_id: 1 benign, 2 rough, 3 ridges; 0 for a synthetic scenario (sites.scenarios).
        seed: Seed the site was generated from.
        size_m: Side length of the square site (m).
        vertices: (V, 3) float64 mesh vertices in G (m).
        triangles: (T, 3) int32 vertex indices, counter-clockwise seen from outside.
        fragile: Fragile-crust patches.
        mission: Suggested start and goals.
        stats: Feature statistics (height histogram, nodule density, overhang count, ...).
        heightfield_m: (nx, ny) heightfield in G (m), node (i, j) at (i, j) * resolution_m;
            the mesh is this heightfield plus any overhang slabs. None for a loaded mesh.
        resolution_m: Heightfield node spacing (m).
        drivable_xy: (N, 2) float32 centres (x, y in G, m) of the drivable 0.2 m blocks,
            >= 2 m inside the map, away from overhangs and >= 1.5 m clear of fragile
            patches: where other goals may go (``sites.goals.pick_goals``). None for a
            loaded mesh.
    """

    site_id: int
    seed: int
    size_m: float
    vertices: np.ndarray
    triangles: np.ndarray
    fragile: tuple[FragilePatch, ...] = ()
    mission: SiteMission | None = None
    stats: dict[str, object] = field(default_factory=dict)
    heightfield_m: np.ndarray | None = None
    resolution_m: float = 0.05
    drivable_xy: np.ndarray | None = None
