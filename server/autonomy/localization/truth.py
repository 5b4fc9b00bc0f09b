"""Ground-truth localizer for the simulator: passes the simulator's pose through."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.localization.state import LocalizerHealth, LocalizerState
from server.autonomy.rover_io import GroundTruth, SensorFrame
from server.autonomy.transforms import Pose

if TYPE_CHECKING:
    from server.autonomy.terrain_map import TerrainMap


class TruthLocalizer:
    """A Localizer that reports the simulator's true pose (sim only; never on hardware).

    Args:
        truth_fn: Returns the current truth: a GroundTruth, a Pose or a (4, 4)
            world_from_rover matrix (e.g. ``sim_rover.truth``).
    """

    def __init__(self, truth_fn: Callable[[], GroundTruth | Pose | np.ndarray]) -> None:
        if not callable(truth_fn):
            raise InvalidInput("TruthLocalizer needs a callable returning the true pose, "
                               "e.g. TruthLocalizer(sim_rover.truth)")
        self._truth_fn = truth_fn

    def update(self, frame: SensorFrame) -> LocalizerState:
        """The true pose at ``frame.t_s``, health OK."""
        truth = self._truth_fn()
        if isinstance(truth, GroundTruth):
            pose = truth.world_from_rover
        elif isinstance(truth, Pose):
            pose = truth
        else:
            m = np.asarray(truth, dtype=float)
            if m.shape != (4, 4):
                raise InvalidInput(f"truth_fn returned shape {m.shape}; return a GroundTruth, "
                                   "a Pose or a 4x4 world_from_rover")
            pose = Pose.from_matrix(m)
        return LocalizerState(t_s=frame.t_s, world_from_rover=pose, health=LocalizerHealth.OK,
                              fitness=1.0, inlier_rmse_m=0.0, detail="ground truth")

    def local_map(self) -> TerrainMap | None:
        """Ground truth builds no map."""
        return None
