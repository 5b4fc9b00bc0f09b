"""The map's ground height under each wheel of the rover where it actually is.

The failure monitor's collapse check asks how far a sunk wheel lies below the map: a
hole the map lacks is a broken crust, a hollow or a ridge's foot the map holds is
terrain. Taking the planned contacts at the nearest path pose for "the map" gave false
collapses off the path (a wheel rolling off a ridge after a detour, where the planned
contacts at the nearest pose lie on the crest). This looks the heights up at the wheels'
own positions instead.

Frames: G (z up), metres. Each wheel's xy is its RoverSpec footprint point at the
rover's pose (tilt ignored); its ground is the *lowest* mapped surface within
``search_radius_m`` of that point, so the nominal footprint's error (the limbs move the
contacts a few cm) and a wheel beside a vertical face never read the crest for ground.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import ndimage

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose, wrap_angle


class GroundBelowWheels:
    """Lowest mapped ground near each wheel, from a TerrainMap's top-surface elevation.

    Args:
        terrain_map: A TerrainMap (``elevation()`` gives its top-surface heights in G).
        spec: Rover geometry (footprint, wheel radius).
        search_radius_m: Radius round each wheel's nominal contact searched for the lowest
            ground (m); default the wheel radius plus 0.1 m.
    """

    def __init__(self, terrain_map: Any, spec: RoverSpec,
                 search_radius_m: float | None = None) -> None:
        r = spec.wheel_radius_m + 0.1 if search_radius_m is None else float(search_radius_m)
        if not (math.isfinite(r) and r > 0):
            raise InvalidInput(f"search_radius_m must be finite and > 0, got {search_radius_m}")
        el = terrain_map.elevation()
        self.x0, self.y0, self.res = float(el.x0), float(el.y0), float(el.resolution_m)
        h = np.asarray(el.heights, dtype=float)
        k = int(math.ceil(r / self.res))
        ii, jj = np.mgrid[-k:k + 1, -k:k + 1]
        disk = (ii * ii + jj * jj) * self.res ** 2 <= r * r
        # NaN (unobserved) columns would poison the minimum: +inf there, NaN again after.
        filled = np.where(np.isfinite(h), h, np.inf)
        low = ndimage.minimum_filter(filled, footprint=disk, mode="nearest")
        self.heights = np.where(np.isfinite(low), low, np.nan)
        self.spec = spec

    def contact_z(self, pose: Pose) -> np.ndarray | None:
        """(4,) lowest mapped ground (m, G) near each wheel at world_from_rover ``pose``.

        None when any wheel is off the map or over unobserved ground (then the monitor
        falls back to its map-free collapse test).
        """
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        fp = self.spec.footprint_array
        wx = pose.x + c * fp[:, 0] - s * fp[:, 1]
        wy = pose.y + s * fp[:, 0] + c * fp[:, 1]
        i = np.rint((wx - self.x0) / self.res).astype(int)
        j = np.rint((wy - self.y0) / self.res).astype(int)
        n, m = self.heights.shape
        if np.any((i < 0) | (i >= n) | (j < 0) | (j >= m)):
            return None
        z = self.heights[i, j]
        return None if not np.all(np.isfinite(z)) else np.asarray(z, dtype=float)


def planned_contact_z(path: Any, path_xy: np.ndarray, pose: Pose) -> np.ndarray:
    """The planned (map-settled) wheel-contact heights (4,) at the path pose nearest the
    rover (G, m): nearest in xy (``path_xy``, (N, 2)), then in yaw among the poses at that
    spot (a turn on the spot holds many poses at one xy, each with its own contacts)."""
    d = np.linalg.norm(path_xy - [pose.x, pose.y], axis=1)
    near = np.flatnonzero(d <= d.min() + 0.05)
    yaws = np.array([path.poses[int(k)].pose.yaw for k in near])
    i = int(near[int(np.argmin(np.abs(wrap_angle(yaws - pose.yaw))))])
    return np.asarray(path.poses[i].contacts_world, dtype=float)[:, 2]
