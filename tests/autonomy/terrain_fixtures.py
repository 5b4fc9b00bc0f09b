"""Small synthetic TerrainMaps for settling, hazard and planner tests (real ESDFs)."""

from __future__ import annotations

import numpy as np

from server.autonomy.mapping.esdf import signed_distance
from server.autonomy.terrain_map import FREE, OCCUPIED, TerrainMap


def occupancy_map(inside: np.ndarray, resolution_m: float, origin: tuple[float, float, float],
                  truncation_m: float = 1.0) -> TerrainMap:
    """Fully observed TerrainMap of a solid mask; surface points = solid voxels next to free."""
    sdf = signed_distance(inside, resolution_m, truncation_m)
    state = np.where(inside, OCCUPIED, FREE).astype(np.uint8)
    free = ~inside
    surf = inside & (
        np.roll(free, 1, 2) | np.roll(free, -1, 2) | np.roll(free, 1, 0)
        | np.roll(free, -1, 0) | np.roll(free, 1, 1) | np.roll(free, -1, 1)
    )
    idx = np.argwhere(surf)
    pts = np.asarray(origin) + idx * resolution_m
    normals = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    return TerrainMap(resolution_m, np.asarray(origin, float), sdf, state, truncation_m,
                      pts, normals, {"kind": "test-occupancy"})


def undercut_map(size_m: float = 8.0, resolution_m: float = 0.05) -> TerrainMap:
    """Ground at z=0; a plate over x in [4, 6], z in [0.25, 0.40] (gap 0.25 m under its
    x=4 edge, a wheel fits under it); from x=6 a ramp descends to the ground at x=7.5."""
    n = int(round(size_m / resolution_m)) + 1
    zmin, nz = -0.5, 40
    x = np.arange(n) * resolution_m
    z = zmin + np.arange(nz) * resolution_m
    xx, zz = np.meshgrid(x, z, indexing="ij")
    solid = zz <= 0.0
    solid |= (xx >= 4.0) & (xx <= 6.0) & (zz >= 0.25) & (zz <= 0.40)
    solid |= (xx >= 5.6) & (xx <= 6.0) & (zz <= 0.40)
    solid |= (xx > 6.0) & (xx <= 7.5) & (zz <= 0.40 * (7.5 - xx) / 1.5)
    inside = np.repeat(solid[:, None, :], n, axis=1)
    return occupancy_map(inside, resolution_m, (0.0, 0.0, zmin))


def smooth_heights(n: int, resolution_m: float, seed: int, amplitude_m: float = 0.15) -> np.ndarray:
    """A random smooth heightfield (sum of a few long-wavelength sinusoids)."""
    rng = np.random.default_rng(seed)
    x = np.arange(n) * resolution_m
    xx, yy = np.meshgrid(x, x, indexing="ij")
    h = np.zeros((n, n))
    for _ in range(4):
        k = rng.uniform(0.3, 1.2, 2)
        ph = rng.uniform(0, 2 * np.pi, 2)
        h += np.sin(k[0] * xx + ph[0]) * np.cos(k[1] * yy + ph[1])
    return amplitude_m * h / 4.0


KERB_Y_M = 2.0
"""The kerb map's motion line: a rover driving along x at this y (yaw 0)."""


def kerb_map(height_m: float = 0.15, inset_m: float = 0.15, resolution_m: float = 0.05) -> TerrainMap:
    """4 m x 4 m flat ground with a kerb ``height_m`` tall for x in [1.5, 2.5], running along x
    inboard of the left wheels of a rover driving along y = ``KERB_Y_M`` at yaw 0: it covers y
    from the chassis centre line (+0.10 m) to ``inset_m`` inboard of the left wheels'
    mid-plane (y = KERB_Y_M + 0.45 - inset_m; the DEM's face then slopes over one cell). The
    inner hubs run 0.05-0.11 m inboard, 0.055 m above the ground: with the default 0.15 m the
    sphere wheels settle level beside the kerb while its face stands within a few centimetres
    of the hubs' inner ends."""
    n = int(round(4.0 / resolution_m)) + 1
    x = np.arange(n) * resolution_m
    xx, yy = np.meshgrid(x, x, indexing="ij")
    kerb = (xx >= 1.5) & (xx <= 2.5) & (yy >= KERB_Y_M + 0.10) & (yy <= KERB_Y_M + 0.45 - inset_m + 1e-9)
    return TerrainMap.from_heightfield(np.where(kerb, height_m, 0.0), resolution_m)
