"""SlamLocalizer: LiDAR odometry + pose graph + registration to the global map (paper II-B).

Pipeline per LiDAR sweep (frames G world/map, O odometry, R rover):
1. The scan goes to R and is range-cropped; odometry (VGICP to a rolling voxel map, gyro
   rotation prior) gives odom_from_rover.
2. A scan past the keyframe thresholds becomes a keyframe: a pose-graph node with an
   odometry edge; with a global map, the last few keyframe clouds are registered to it
   (GICP; the newest cloud alone first, the window if that is rejected) and an accepted
   fix adds a prior; revisited places add loop closures. open3d
   re-optimises and map_from_odom = keyframe estimate * inv(odom keyframe pose).
3. world_from_rover = map_from_odom * odom_from_rover.
At start-up the first scan is relocalized in the global map around the initial guess; if
that fails the localizer is LOST (and retries) rather than reporting a wrong pose.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.global_registration import GlobalFix, GlobalRegistrar
from server.autonomy.localization.keyframe_clouds import KeyframeClouds
from server.autonomy.localization.local_map import LocalMapWindow
from server.autonomy.localization.loop_closure import LoopCloser
from server.autonomy.localization.motion_prior import MotionPrior
from server.autonomy.localization.odometry import ScanOdometry, scan_to_rover
from server.autonomy.localization.pose_graph import PoseGraph
from server.autonomy.localization.se3 import inverse, rotation_angle, transform_points
from server.autonomy.localization.state import LocalizerHealth, LocalizerState
from server.autonomy.rover_io import SensorFrame
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose

if TYPE_CHECKING:
    from server.autonomy.terrain_map import TerrainMap

RELOC_RETRY_SCANS = 10
"""While LOST, relocalization is retried every this many scans."""


class SlamLocalizer:
    """The rover's LiDAR localizer (implements the Localizer protocol).

    Args:
        spec: Rover spec (LiDAR mount).
        global_map: The a-priori map, or None for odometry + loop closures only (local-map
            navigation): then the initial guess is taken as the truth.
        initial_guess: Rough pose of R in G at start-up (up to ~1 m / 10 deg off).
        seed: Reserved for randomised choices (none are made: the pipeline is deterministic).
        config: Tuning.
    """

    def __init__(self, spec: RoverSpec, global_map: TerrainMap | None, initial_guess: Pose,
                 seed: int = 0, config: SlamConfig | None = None) -> None:
        if not isinstance(initial_guess, Pose):
            raise InvalidInput("initial_guess must be a Pose (x, y, z, qw, qx, qy, qz) in G")
        self.spec = spec
        self.config = config or SlamConfig()
        self.seed = int(seed)
        self._guess = initial_guess.matrix()
        self._registrar: GlobalRegistrar | None = None
        if global_map is not None:
            if len(global_map.surface_points) < 100:
                raise InvalidInput("the global map has fewer than 100 surface points; build it "
                                   "from a survey first or pass global_map=None")
            normals = getattr(global_map, "surface_normals", None)
            self._registrar = GlobalRegistrar(global_map.surface_points, self.config, normals)
        self._odom: ScanOdometry | None = None
        cfg = self.config
        if cfg.pose_graph_window_keyframes < max(cfg.global_window_keyframes, 2):
            raise InvalidInput("pose_graph_window_keyframes must be at least "
                               f"global_window_keyframes ({cfg.global_window_keyframes}) and 2")
        self._graph = PoseGraph(cfg.pose_graph_window_keyframes)
        self._window = LocalMapWindow(spec.lidar.mount_in_rover_m, self.config.local_map_keyframes,
                                      self.config.local_map_resolution_m)
        self._loops = LoopCloser(self.config)
        self._kf_odom: dict[int, np.ndarray] = {}  # the newest global_window_keyframes
        self._kf_clouds = KeyframeClouds(cfg.pose_graph_window_keyframes, cfg.loop_cloud_spacing_m)
        self._map_from_odom = np.eye(4)
        self._odom_pose = np.eye(4)
        self._prior = MotionPrior(spec, use_wheels=self.config.use_wheel_odometry)
        self._last_t: float | None = None
        self._scans_since_reloc = 0
        self._sweeps = 0
        self._last_kf_t = 0.0
        self._rejections = 0
        self._odom_failures = 0
        self._lost_reason = ""
        self._last_fix: GlobalFix | None = None
        self._fitness = 0.0
        self._rmse = 0.0
        self._degenerate = False
        self._stats: dict[str, float] = {"scans": 0, "keyframes": 0, "global_accepted": 0,
                                         "global_rejected": 0, "loops": 0, "scan_ms_total": 0.0,
                                         "scan_cpu_ms_total": 0.0}
        self._state = LocalizerState(t_s=0.0, world_from_rover=initial_guess,
                                     health=LocalizerHealth.LOST, fitness=0.0, inlier_rmse_m=0.0,
                                     detail="waiting for the first LiDAR scan")

    @property
    def started(self) -> bool:
        return self._odom is not None

    def update(self, frame: SensorFrame) -> LocalizerState:
        """Integrate the gyro and, when the frame has a sweep, process it."""
        if self._last_t is not None:
            dt = float(frame.t_s) - self._last_t
            if dt < 0:
                raise InvalidInput(f"sensor frames went back in time ({dt:.3f} s); feed them "
                                   "in order")
            self._prior.add(frame, dt)
        else:
            self._prior.add(frame, 0.0)  # records the encoders
        self._last_t = float(frame.t_s)
        if frame.lidar is None:
            return self._emit(frame.t_s)
        t0 = time.perf_counter()
        c0 = time.process_time()
        self._sweeps += 1
        if self._odom is None or self._sweeps % self.config.odom_every_scans == 0:
            pts = scan_to_rover(frame.lidar.points_sensor, self.spec.lidar.mount_in_rover_m,
                                self.config.min_range_m, self.config.max_range_m)
            if self._odom is None:
                self._start(pts)
            else:
                self._track(pts, self._prior.prev_from_cur, self._prior.covariance())
            self._prior.reset()
        self._stats["scans"] += 1
        self._stats["scan_ms_total"] += (time.perf_counter() - t0) * 1e3
        self._stats["scan_cpu_ms_total"] += (time.process_time() - c0) * 1e3
        return self._emit(frame.lidar.t_s)

    # -- start-up -----------------------------------------------------------------------
    def _start(self, pts: np.ndarray) -> None:
        if len(pts) < 50:
            self._lost_reason = f"first scan has only {len(pts)} usable returns"
            return
        if self._registrar is not None:
            if self._scans_since_reloc > 0:
                self._scans_since_reloc = (self._scans_since_reloc + 1) % RELOC_RETRY_SCANS
                return
            fix = self._registrar.relocalize(pts, self._guess)
            self._scans_since_reloc = 1
            self._record_fix(fix)
            if not fix.accepted:
                self._lost_reason = f"start-up relocalization failed: {fix.reason}"
                return
            world_from_rover = fix.world_from_rover
            sig_xyz, sig_rot = self.config.global_sigma_xyz_m, self.config.global_sigma_rot_rad
        else:
            world_from_rover = self._guess
            sig_xyz, sig_rot = 1e-3, 1e-4
        self._odom = ScanOdometry(self.config)
        step = self._odom.update(pts)
        self._odom_pose = step.odom_from_rover
        self._map_from_odom = world_from_rover @ inverse(step.odom_from_rover)
        self._add_keyframe(step.odom_from_rover, pts, step.points_rover, sig_rot, sig_xyz)
        self._lost_reason = ""

    # -- tracking -----------------------------------------------------------------------
    def _track(self, pts: np.ndarray, motion: np.ndarray, motion_cov: np.ndarray) -> None:
        assert self._odom is not None
        assert self._last_t is not None
        due = self._last_t - self._last_kf_t >= self.config.keyframe_interval_s
        step = self._odom.update(pts, motion, motion_cov,
                                 translation_known=self.config.use_wheel_odometry,
                                 force_keyframe=due)
        self._odom_pose = step.odom_from_rover
        if not step.ok:
            self._odom_failures += 1
            if self._odom_failures > 3:
                self._lost_reason = f"odometry failed {self._odom_failures} scans in a row " \
                                    f"(fitness {step.fitness:.2f})"
            return
        if self._odom_failures > 3 and self._lost_reason.startswith("odometry"):
            self._lost_reason = ""
        self._odom_failures = 0
        if not step.keyframe:
            return
        prev = self._kf_odom[self._graph.n_keyframes - 1]
        rel = inverse(prev) @ step.odom_from_rover
        dist = float(np.linalg.norm(rel[:3, 3]))
        sig_xyz = 0.002 + self.config.odom_sigma_per_m * dist
        sig_rot = 0.0005 + self.config.odom_sigma_rot_per_rad * rotation_angle(rel[:3, :3]) \
            + 0.0005 * dist
        key = self._add_keyframe(step.odom_from_rover, pts, step.points_rover, sig_rot, sig_xyz,
                                 rel)
        if self._registrar is not None and key % self.config.global_every_keyframes == 0:
            self._global_update(key)
        elif self._registrar is None:
            # Odometry only: report how well this keyframe fits the previous one.
            reg = self._loops.verify(key - 1, key, rel, self._kf_clouds)
            self._fitness, self._rmse = reg.fitness, reg.inlier_rmse_m
            self._degenerate = self._degenerate or reg.degenerate
        loop = self._loops.try_close(key, self._graph.positions(), self._graph.pose,
                                     self._kf_clouds)
        if loop is not None:
            j, j_from_key, fitness, rmse = loop
            self._graph.add_loop(j, key, j_from_key, 0.002, 0.02)
            self._stats["loops"] += 1
            if self._registrar is None:
                self._fitness, self._rmse = fitness, rmse
        self._graph.optimize()
        self._map_from_odom = self._graph.pose(key) @ inverse(step.odom_from_rover)

    def _add_keyframe(self, odom_pose: np.ndarray, pts_full: np.ndarray, pts_ds: np.ndarray,
                      sig_rot: float, sig_xyz: float, rel: np.ndarray | None = None) -> int:
        key = self._graph.add_keyframe(self._map_from_odom @ odom_pose, rel, sig_rot, sig_xyz)
        self._last_kf_t = self._last_t if self._last_t is not None else 0.0
        self._kf_odom[key] = odom_pose.copy()
        self._kf_odom.pop(key - self.config.global_window_keyframes, None)
        self._kf_clouds.add(key, pts_ds, self._graph.positions())
        self._window.add(key, pts_full)
        self._stats["keyframes"] += 1
        if key == 0:
            self._graph.optimize()
        return key

    def _global_update(self, key: int) -> None:
        assert self._registrar is not None
        n = self.config.global_window_keyframes
        kf_odom = self._kf_odom[key]
        clouds = [transform_points(inverse(kf_odom) @ self._kf_odom[j], self._kf_clouds.get(j))
                  for j in range(max(0, key - n + 1), key + 1)]
        guess = self._map_from_odom @ kf_odom
        if self._lost_reason and self._rejections >= self.config.lost_after_rejections:
            register = self._registrar.relocalize
        else:
            register = self._registrar.track
        # The newest keyframe's cloud first: the window is merged with odometry's relative
        # poses, and those follow the wheels where the LiDAR constrains little, so wheel
        # slip (and gyro tilt drift) between keyframes smears the merged cloud: on site 2
        # its fits were 10-20 cm off with 0.4 deg of yaw and a truncated rms above the
        # acceptance limit, while the single cloud fitted to ~1 cm. The window is the
        # fallback, for a single scan too sparse or too smooth to be accepted.
        fix = register(clouds[-1], guess)
        if not fix.accepted and len(clouds) > 1:
            merged = register(np.concatenate(clouds), guess)
            if merged.accepted:
                fix = merged
        self._record_fix(fix)
        if fix.accepted:
            info = fix.registration.noise_information(self.config.global_sigma_xyz_m,
                                                      self.config.global_sigma_rot_rad)
            self._graph.add_prior_information(key, fix.world_from_rover, info)
            self._rejections = 0
            self._lost_reason = ""
        else:
            self._rejections += 1
            if self._rejections >= self.config.lost_after_rejections:
                self._lost_reason = (f"{self._rejections} global registrations in a row "
                                     f"rejected (last: {fix.reason})")

    def _record_fix(self, fix: GlobalFix) -> None:
        self._last_fix = fix
        self._fitness = fix.registration.fitness
        self._rmse = fix.registration.inlier_rmse_m
        self._degenerate = fix.registration.degenerate
        self._stats["global_accepted" if fix.accepted else "global_rejected"] += 1

    # -- output -------------------------------------------------------------------------
    def _emit(self, t_s: float) -> LocalizerState:
        if self._odom is None or self._lost_reason:
            health, detail = LocalizerHealth.LOST, self._lost_reason or "waiting for the first LiDAR scan"
            pose = self._state.world_from_rover if self._odom is None else \
                Pose.from_matrix(self._map_from_odom @ self._odom_pose)
        else:
            # Sweeps skipped by odom_every_scans: the wheel-inertial motion since the last
            # registered one (only while tracking; identity right after a registration).
            pose = Pose.from_matrix(self._map_from_odom @ self._odom_pose
                                    @ self._prior.prev_from_cur)
            if self._odom_failures or self._degenerate or self._rejections:
                health = LocalizerHealth.DEGRADED
                detail = ("odometry registration failed" if self._odom_failures else
                          "degenerate geometry" if self._degenerate else
                          f"global registration rejected: {self._last_fix.reason}"
                          if self._last_fix is not None else "degraded")
            else:
                health = LocalizerHealth.OK
                detail = "global map" if self._registrar is not None else "odometry only"
        stats = dict(self._stats)
        stats["mean_scan_ms"] = stats["scan_ms_total"] / max(stats["scans"], 1)
        stats["mean_scan_cpu_ms"] = stats["scan_cpu_ms_total"] / max(stats["scans"], 1)
        self._state = LocalizerState(t_s=float(t_s), world_from_rover=pose, health=health,
                                     fitness=float(self._fitness),
                                     inlier_rmse_m=float(self._rmse if np.isfinite(self._rmse)
                                                         else -1.0),
                                     degenerate=bool(self._degenerate), detail=detail,
                                     stats=stats)
        return self._state

    def keyframe_poses(self) -> list[np.ndarray]:
        """Optimised keyframe poses world_from_rover (4, 4), oldest first."""
        return self._graph.poses()

    def local_map(self) -> TerrainMap | None:
        """The rolling-window local TerrainMap (None before the first keyframe)."""
        poses = {k: self._graph.pose(k) for k in self._window.keys}
        return self._window.build(poses, {"source": "SlamLocalizer"})
