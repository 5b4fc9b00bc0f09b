"""Registration of LiDAR clouds to the a-priori global map (GICP, small_gicp).

Two uses: *tracking* refines a good guess (the odometry pose corrected by map->odom) every
few keyframes; *relocalization* at start-up searches a grid of hypotheses around a rough
initial guess (coarse then fine GICP) and accepts the best one only if it fits well, is
well constrained, is unambiguous and lies inside the search region. Otherwise it reports
failure rather than a wrong pose. Frames: G world (the map), R rover.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.localization.config import SlamConfig
from server.autonomy.localization.registration import (
    Registration,
    Surface,
    Target,
    check_points,
    preprocess,
    register,
)
from server.autonomy.localization.se3 import inverse, rotation_angle
from server.autonomy.transforms import rpy_to_matrix

COARSE_DOWNSAMPLE_M = 0.5
COARSE_CORRESPONDENCE_M = 2.0
AMBIGUITY_RATIO = 1.3
"""A distinct solution within this factor of the best truncated rms makes it ambiguous."""
REFINE_TOP = 4
"""Distinct coarse solutions refined with fine GICP during relocalization."""


@dataclass(frozen=True)
class GlobalFix:
    """A global registration and its verdict.

    Attributes:
        registration: The best registration found (world_from_rover as target_from_source).
        accepted: Whether it passes every check.
        reason: "ok" or what failed (fitness, rmse, degenerate, ambiguous, outside search).
        hypotheses: Number of initial guesses tried.
    """

    registration: Registration
    accepted: bool
    reason: str
    hypotheses: int = 1

    @property
    def world_from_rover(self) -> np.ndarray:
        return self.registration.target_from_source


class GlobalRegistrar:
    """Registers rover-frame clouds to the global map's surface points.

    Args:
        global_points: (N, 3) surface points of the global map in G (m).
        config: Thresholds and downsampling.
        global_normals: (N, 3) their unit normals (TerrainMap.surface_normals), used to
            score registrations at full resolution; estimated if None.
    """

    def __init__(self, global_points: np.ndarray, config: SlamConfig,
                 global_normals: np.ndarray | None = None) -> None:
        pts = check_points(global_points, "global map surface points")
        self.config = config
        self.fine = Target(pts, config.global_downsample_m)
        self.coarse = Target(pts, COARSE_DOWNSAMPLE_M)
        self.surface = Surface(pts, global_normals)

    def _verdict(self, reg: Registration, guess: np.ndarray, max_m: float,
                 max_rad: float) -> tuple[bool, str]:
        cfg = self.config
        corr = inverse(guess) @ reg.target_from_source
        if reg.fitness < cfg.accept_fitness:
            return False, f"fitness {reg.fitness:.2f} < {cfg.accept_fitness:.2f}"
        if reg.inlier_rmse_m > cfg.accept_rmse_m:
            return False, f"inlier rmse {reg.inlier_rmse_m:.3f} m > {cfg.accept_rmse_m:.3f} m"
        if reg.truncated_rms_m > cfg.accept_truncated_rms_m:
            return False, (f"truncated rms {reg.truncated_rms_m:.3f} m > "
                           f"{cfg.accept_truncated_rms_m:.3f} m")
        if reg.degenerate:
            return False, f"degenerate geometry (weakest sigma {reg.sigma_m:.2f} m)"
        shift = float(np.linalg.norm(corr[:3, 3]))
        turn = rotation_angle(corr[:3, :3])
        if shift > max_m or turn > max_rad:
            return False, (f"correction {shift:.2f} m / {np.degrees(turn):.1f} deg is outside "
                           f"the search region {max_m:.2f} m / {np.degrees(max_rad):.1f} deg")
        return True, "ok"

    def track(self, points_rover: np.ndarray, guess_world_from_rover: np.ndarray) -> GlobalFix:
        """Refine a good guess with fine GICP; accept within max_correction_m/_rad."""
        cfg = self.config
        source = preprocess(points_rover, cfg.global_downsample_m)
        reg = register(self.fine, source, guess_world_from_rover, cfg.global_max_correspondence_m,
                       surface=self.surface)
        ok, why = self._verdict(reg, guess_world_from_rover, cfg.max_correction_m,
                                cfg.max_correction_rad)
        return GlobalFix(reg, ok, why)

    def relocalize(self, points_rover: np.ndarray, guess_world_from_rover: np.ndarray) -> GlobalFix:
        """Search around a rough guess (up to reloc_search_m / reloc_search_rad off).

        Hypotheses: a 3x3 grid of positions (step reloc_search_m / 2) times 3 headings (step
        reloc_search_rad / 2) around the guess; each is refined coarse-to-fine. The best by
        truncated rms is accepted only if it passes the checks and no distinct solution
        (> 0.3 m or 3 deg away) fits nearly as well (AMBIGUITY_RATIO).
        """
        cfg = self.config
        guess = np.asarray(guess_world_from_rover, dtype=float)
        if guess.shape != (4, 4) or not np.all(np.isfinite(guess)):
            raise InvalidInput("relocalize needs a finite 4x4 world_from_rover initial guess")
        coarse_src = preprocess(points_rover, COARSE_DOWNSAMPLE_M)
        fine_src = preprocess(points_rover, cfg.global_downsample_m)
        step_m = cfg.reloc_search_m / 2.0
        step_rad = cfg.reloc_search_rad / 2.0
        coarse: list[Registration] = []
        for dx, dy, dyaw in itertools.product((-1, 0, 1), (-1, 0, 1), (-1, 0, 1)):
            h = guess.copy()
            h[:3, :3] = rpy_to_matrix(0.0, 0.0, dyaw * step_rad) @ guess[:3, :3]
            h[:2, 3] += (dx * step_m, dy * step_m)
            coarse.append(register(self.coarse, coarse_src, h, COARSE_CORRESPONDENCE_M, 15))
        # Refine the best distinct coarse solutions only.
        seeds: list[np.ndarray] = []
        for reg in sorted(coarse, key=lambda r: -r.fitness):
            t = reg.target_from_source
            if all(np.linalg.norm(t[:3, 3] - s[:3, 3]) > 0.3 for s in seeds):
                seeds.append(t)
            if len(seeds) == REFINE_TOP:
                break
        results = [register(self.fine, fine_src, t, cfg.global_max_correspondence_m,
                            surface=self.surface) for t in seeds]
        order = sorted(range(len(results)), key=lambda i: results[i].truncated_rms_m)
        self.last_candidates = [results[i] for i in order]
        best = results[order[0]]
        ok, why = self._verdict(best, guess, cfg.reloc_search_m * 1.5, cfg.reloc_search_rad * 1.5)
        if ok:
            for i in order[1:]:
                other = results[i]
                if other.truncated_rms_m > AMBIGUITY_RATIO * best.truncated_rms_m:
                    break
                rel = inverse(best.target_from_source) @ other.target_from_source
                if (np.linalg.norm(rel[:3, 3]) > 0.3
                        or rotation_angle(rel[:3, :3]) > np.radians(3.0)):
                    ok, why = False, (f"ambiguous: two solutions {np.linalg.norm(rel[:3, 3]):.2f}"
                                      f" m apart fit {best.truncated_rms_m:.4f} and "
                                      f"{other.truncated_rms_m:.4f} m (truncated rms)")
                    break
        return GlobalFix(best, ok, why, hypotheses=len(coarse))
