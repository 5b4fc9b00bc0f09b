"""Simulated tripod survey (Leica BLK360-like, RoverSpec.survey) of a site mesh.

Each station stands ``survey.height_m`` above the ground under it and sweeps 360 deg of
azimuth and ``vertical_fov_deg`` of elevation (from 90 deg up to ``90 - fov/2``, i.e. a blind
cone under the tripod) in ``step_deg`` steps. Rays are cast against the mesh with open3d
(MeshRaycaster); returns get Gaussian range noise. Occlusion shadows, the blind cone and
range limits are what the geometry gives: nothing is painted in. Frames: G, metres.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC, SurveyScannerSpec
from server.sim.raycast import MeshRaycaster

DEFAULT_STATION_SPACING_M = 12.0


@dataclass
class SurveyScan:
    """Returns of a survey, kept station by station (a map build frees each station's
    returns once they are integrated, and no (N, 3) array of all of them is ever made).

    Attributes:
        station_origins: (S, 3) scanner centres in G (m).
        station_returns: S arrays (M_s, 3) float32, the returns of each station in G (m).
        rays_cast: Rays cast in total (hits and misses).
        cast_s: Wall time spent ray casting (s).
        cast_cpu_s: CPU time of this process (all threads) while ray casting (s).
    """

    station_origins: np.ndarray
    station_returns: list[np.ndarray]
    rays_cast: int
    cast_s: float
    cast_cpu_s: float = 0.0

    @property
    def points(self) -> np.ndarray:
        """(N, 3) float32 returns of all stations, station by station (a new array)."""
        return np.concatenate([np.zeros((0, 3), np.float32), *self.station_returns])

    @property
    def station_index(self) -> np.ndarray:
        """(N,) int32 station of each return of :attr:`points`, non-decreasing."""
        return np.repeat(np.arange(len(self.station_returns), dtype=np.int32),
                         [len(p) for p in self.station_returns])

    @property
    def n_returns(self) -> int:
        return sum(len(p) for p in self.station_returns)

    def station_points(self, s: int) -> np.ndarray:
        """(M, 3) returns of station ``s``."""
        return self.station_returns[s]

    def bounds(self) -> np.ndarray:
        """(2, 3) lowest and highest coordinates over all returns (G, m)."""
        kept = [p for p in self.station_returns if len(p)]
        if not kept:
            raise InvalidInput("the survey has no returns; check the site and the stations")
        return np.stack([np.min([p.min(axis=0) for p in kept], axis=0),
                         np.max([p.max(axis=0) for p in kept], axis=0)])


def scan_directions(spec: SurveyScannerSpec) -> np.ndarray:
    """(A*E, 3) float32 unit ray directions of one station's sweep."""
    n_az = int(round(spec.horizontal_fov_deg / spec.step_deg))
    el_min = 90.0 - spec.vertical_fov_deg / 2.0
    n_el = int(math.floor((90.0 - el_min) / spec.step_deg))  # stop one step below the zenith
    az = np.deg2rad(np.arange(n_az) * spec.step_deg)
    el = np.deg2rad(el_min + np.arange(n_el) * spec.step_deg)
    ca, sa = np.cos(az)[:, None], np.sin(az)[:, None]
    ce, se = np.cos(el)[None, :], np.sin(el)[None, :]
    d = np.stack([ca * ce, sa * ce, np.broadcast_to(se, (n_az, n_el))], axis=2)
    return d.reshape(-1, 3).astype(np.float32)


def ground_height(raycaster: MeshRaycaster, xy: np.ndarray, z_top: float) -> np.ndarray:
    """Top-surface height of the mesh under each (N, 2) point (m); NaN off the mesh."""
    o = np.column_stack([xy, np.full(len(xy), z_top)])
    t, _ = raycaster.cast(o, np.tile([0.0, 0.0, -1.0], (len(xy), 1)))
    return z_top - t


def station_layout(
    raycaster: MeshRaycaster,
    size_m: float,
    z_top: float,
    spacing_m: float = DEFAULT_STATION_SPACING_M,
    seed: int = 0,
    height_m: float = DEFAULT_SPEC.survey.height_m,
    keep_clear_xy: np.ndarray | None = None,
    clear_radius_m: float = 2.5,
) -> np.ndarray:
    """Jittered grid of stations over [0, size_m]^2, ``height_m`` above the ground (G, m).

    ``ceil(size / spacing)`` stations per side (at least 2), each jittered by up to 15 % of
    the spacing with ``np.random.default_rng(seed)``. Stations are then pushed at least
    ``clear_radius_m`` away from each ``keep_clear_xy`` point (N, 2): the ground under a
    tripod lies in its blind cone, so a surveyor sets up away from where the rover will start
    and where its goals lie.
    """
    if not (size_m > 0 and spacing_m > 0):
        raise InvalidInput("size_m and spacing_m must be positive")
    n = max(2, math.ceil(size_m / spacing_m))
    step = size_m / n
    c = (np.arange(n) + 0.5) * step
    xy = np.stack(np.meshgrid(c, c, indexing="ij"), axis=2).reshape(-1, 2)
    rng = np.random.default_rng(seed)
    xy = xy + rng.uniform(-0.15, 0.15, xy.shape) * step
    if keep_clear_xy is not None and len(keep_clear_xy):
        xy = _push_clear(xy, np.asarray(keep_clear_xy, float).reshape(-1, 2), clear_radius_m)
        xy = np.clip(xy, 0.0, size_m)
    z = ground_height(raycaster, xy, z_top)
    keep = np.isfinite(z)
    return np.column_stack([xy[keep], z[keep] + height_m])


def _push_clear(xy: np.ndarray, points: np.ndarray, radius_m: float) -> np.ndarray:
    """Move each station radially out of the ``radius_m`` disc of every point (a few passes)."""
    xy = xy.copy()
    for _ in range(4):
        d = xy[:, None, :] - points[None, :, :]  # (S, P, 2)
        dist = np.linalg.norm(d, axis=2)
        near = dist < radius_m
        if not near.any():
            break
        for s, p in zip(*np.nonzero(near), strict=True):
            v = d[s, p] if dist[s, p] > 1e-6 else np.array([1.0, 0.0])
            xy[s] = points[p] + v / np.linalg.norm(v) * radius_m * 1.01
    return xy


def simulate_survey(
    vertices: np.ndarray,
    triangles: np.ndarray,
    size_m: float,
    spec: SurveyScannerSpec = DEFAULT_SPEC.survey,
    stations: np.ndarray | None = None,
    spacing_m: float = DEFAULT_STATION_SPACING_M,
    seed: int = 0,
    raycaster: MeshRaycaster | None = None,
    keep_clear_xy: np.ndarray | None = None,
) -> SurveyScan:
    """Survey a mesh from a station grid (or the given stations).

    Args:
        vertices: (V, 3) mesh vertices in G (m).
        triangles: (T, 3) vertex indices.
        size_m: Site side (m); stations are laid out over [0, size_m]^2.
        spec: Scanner model (FOV, step, noise, range).
        stations: Optional (S, 3) scanner centres; default :func:`station_layout`.
        spacing_m: Station grid spacing (m) when ``stations`` is None.
        seed: Seeds the station jitter and the range noise.
        raycaster: Reuse an existing MeshRaycaster of the same mesh.
        keep_clear_xy: (N, 2) places no tripod may stand on (see :func:`station_layout`).

    Returns:
        The returns of every station (misses and hits beyond max range dropped).
    """
    rc = raycaster if raycaster is not None else MeshRaycaster(vertices, triangles)
    z_top = float(np.max(vertices[:, 2])) + 10.0
    if stations is None:
        stations = station_layout(rc, size_m, z_top, spacing_m, seed, spec.height_m,
                                  keep_clear_xy=keep_clear_xy)
    stations = np.asarray(stations, dtype=np.float64).reshape(-1, 3)
    if len(stations) == 0:
        raise InvalidInput("no survey station stands on the mesh; check the site bounds")
    dirs = scan_directions(spec)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    pts = []
    cast_s = cast_cpu_s = 0.0
    rays = np.empty((len(dirs), 6), dtype=np.float32)
    rays[:, 3:] = dirs
    for o in stations:
        t0, c0 = time.perf_counter(), time.process_time()
        rays[:, :3] = o
        t = rc.cast_unit_rays(rays)
        cast_s += time.perf_counter() - t0
        cast_cpu_s += time.process_time() - c0
        hit = t <= spec.max_range_m
        r = t[hit] + rng.normal(0.0, spec.range_noise_m, int(hit.sum()))
        p = (o + dirs[hit].astype(np.float64) * r[:, None]).astype(np.float32)
        pts.append(p)
    return SurveyScan(
        station_origins=stations,
        station_returns=pts,
        rays_cast=len(dirs) * len(stations),
        cast_s=cast_s,
        cast_cpu_s=cast_cpu_s,
    )
