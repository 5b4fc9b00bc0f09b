"""Simulated HDL-32E-like spinning LiDAR: ray casting on the site mesh with open3d.

Frames: the LiDAR frame L sits at ``spec.lidar.mount_in_rover_m`` in the rover frame R with
its axes parallel to R (x forward, y left, z up). Returns are expressed in L, in metres.
A sweep is taken at one instant (no motion distortion): the rover moves ~1 cm per 0.1 s
sweep at its nominal speed, below the range noise.

The rover's own body is masked with a fixed per-ray mask computed once from the body mesh
in its nominal pose (server/sim/rover_body.py): rays that would hit the chassis, limbs,
hubs or wheels are removed, as a real driver's self-filter does.

Cost: one sweep of 32 x 1024 rays on a 1.28 M-triangle site is one open3d ``cast_rays`` on a
BVH built once (warmed at construction, so the build is set-up time, not sweep time); the
ray batch is assembled in float32 and only the hit distances are converted. ``start_scan``
runs a sweep on a worker thread (open3d releases the GIL while casting), so the caller can
step the physics meanwhile; the result is identical to ``scan``.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import LidarScan
from server.autonomy.rover_spec import RoverSpec
from server.sim.raycast import MeshRaycaster
from server.sim.rover_body import rover_body_mesh

BODY_MASK_MARGIN_M = 0.02
"""Body shapes are grown by this much for the self-mask (covers small pose deviations)."""
CAST_THREADS = 1
"""open3d threads per sweep. The sweep is cast on a worker thread beside the physics (the
main thread); with open3d's default (all cores) its thread pool competed with the physics
for the 2 cores: the LiDAR cost 162 instead of 88 ms of process CPU per simulated second
(site 1, 32 x 1024 rays at 10 Hz, machine load ~6). Each ray's result is the same."""


def beam_directions(spec: RoverSpec) -> np.ndarray:
    """Unit ray directions in L, beam-major: (beams * azimuth_steps, 3).

    Row ``b * azimuth_steps + k`` is beam ``b`` (elevation from ``elevation_max_deg`` down
    to ``elevation_min_deg``) at azimuth ``2 pi k / azimuth_steps`` from L's x axis.
    """
    el = spec.lidar.elevations_rad()
    az = np.arange(spec.lidar.azimuth_steps) * (2.0 * np.pi / spec.lidar.azimuth_steps)
    e, a = np.meshgrid(el, az, indexing="ij")
    d = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1)
    return d.reshape(-1, 3)


class LidarModel:
    """The rover's LiDAR on one static terrain mesh.

    Args:
        spec: Rover spec; ``spec.lidar`` gives beams, azimuth steps, noise and range.
        vertices: (V, 3) terrain mesh vertices in G (m).
        triangles: (T, 3) vertex indices.
        seed: Noise seed. A sweep's noise is drawn from ``(seed, t_s)``, so the same seed
            and time give the same sweep whatever the call order.
        raycaster: A MeshRaycaster already built on this same mesh, to share its BVH
            (vertices and triangles are then not read); None builds one.
    """

    def __init__(self, spec: RoverSpec, vertices: np.ndarray, triangles: np.ndarray,
                 seed: int, raycaster: MeshRaycaster | None = None) -> None:
        self.spec = spec
        self.seed = int(seed)
        self._raycaster = raycaster if raycaster is not None else MeshRaycaster(vertices, triangles)
        self._raycaster.warm_up()
        self.directions_lidar = beam_directions(spec)
        self.rover_from_lidar = np.eye(4)
        self.rover_from_lidar[:3, 3] = spec.lidar.mount_in_rover_m
        self.body_mask = self._compute_body_mask()
        self._keep = ~self.body_mask
        self._dirs_keep = np.ascontiguousarray(self.directions_lidar[self._keep])
        self._dirs_keep32 = self._dirs_keep.astype(np.float32)
        self._worker: ThreadPoolExecutor | None = None

    def _compute_body_mask(self) -> np.ndarray:
        """(rays,) bool: True where the ray hits the rover's body in its nominal pose."""
        v, t = rover_body_mesh(self.spec, margin_m=BODY_MASK_MARGIN_M)
        lidar_from_rover = np.linalg.inv(self.rover_from_lidar)
        v_l = v @ lidar_from_rover[:3, :3].T + lidar_from_rover[:3, 3]
        body = MeshRaycaster(v_l, t)
        origins = np.zeros_like(self.directions_lidar)
        rng, _ = body.cast(origins, self.directions_lidar, max_range_m=5.0)
        return np.asarray(np.isfinite(rng))

    @property
    def rays_per_sweep(self) -> int:
        return int(self.directions_lidar.shape[0])

    def world_from_lidar(self, world_from_rover: np.ndarray) -> np.ndarray:
        """(4, 4) pose of L in G for a rover pose."""
        return np.asarray(world_from_rover, float) @ self.rover_from_lidar

    def scan(self, world_from_rover: np.ndarray, t_s: float) -> LidarScan:
        """One sweep from the rover pose ``world_from_rover`` (4, 4), at time ``t_s`` (s).

        Returns:
            LidarScan with (N, 3) float64 returns in L: the rays that hit the terrain within
            ``max_range_m``, minus the body mask, with Gaussian range noise along the ray.

        Raises:
            InvalidInput: the pose is not a finite 4x4 rigid transform.
        """
        t = np.asarray(world_from_rover, dtype=float)
        if t.shape != (4, 4) or not np.all(np.isfinite(t)):
            raise InvalidInput(f"world_from_rover must be a finite 4x4 transform, got shape "
                               f"{t.shape}; pass the rover pose as a homogeneous matrix")
        rot = t[:3, :3]
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-5):
            raise InvalidInput("world_from_rover's rotation block is not orthonormal; "
                               "build it with Pose.matrix() or rpy_to_matrix")
        w_l = t @ self.rover_from_lidar
        rays = np.empty((len(self._dirs_keep32), 6), dtype=np.float32)
        rays[:, :3] = w_l[:3, 3].astype(np.float32)
        np.matmul(self._dirs_keep32, w_l[:3, :3].T.astype(np.float32), out=rays[:, 3:])
        rng = self._raycaster.cast_unit_rays(rays, nthreads=CAST_THREADS)
        hit = rng <= self.spec.lidar.max_range_m
        gen = np.random.default_rng([self.seed, int(round(float(t_s) * 1e6)) & 0x7FFFFFFF])
        noisy = rng[hit].astype(np.float64) + gen.normal(0.0, self.spec.lidar.range_noise_m, int(hit.sum()))
        noisy = np.maximum(noisy, 0.0)
        points = self._dirs_keep[hit] * noisy[:, None]
        return LidarScan(t_s=float(t_s), points_sensor=points)

    def start_scan(self, world_from_rover: np.ndarray, t_s: float) -> Future[LidarScan]:
        """Start ``scan(world_from_rover, t_s)`` on this model's worker thread.

        The pose is copied now; the sweep equals ``scan``'s. Take the result with
        ``future.result()`` (it re-raises ``scan``'s errors). Call ``close`` when done.
        """
        if self._worker is None:
            self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="lidar")
        return self._worker.submit(self.scan, np.array(world_from_rover, dtype=float), float(t_s))

    def close(self) -> None:
        """Stop the worker thread, if any (waits for a running sweep; idempotent)."""
        if self._worker is not None:
            self._worker.shutdown(wait=True)
            self._worker = None
