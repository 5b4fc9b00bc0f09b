"""The Localizer protocol and the state every localizer reports.

Frames: G world (the global map's frame, "map"), O odometry (where scan-to-scan odometry
integrates, drifting from G), R rover. ``world_from_rover`` is the best estimate of R in G.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from server.autonomy.rover_io import SensorFrame
from server.autonomy.transforms import Pose

if TYPE_CHECKING:
    from server.autonomy.terrain_map import TerrainMap


class LocalizerHealth(StrEnum):
    """How far the estimate can be trusted.

    OK: registration is consistent and well constrained. DEGRADED: odometry only (no recent
    accepted global registration), or weak/degenerate geometry; usable with care. LOST: the
    localizer cannot say where the rover is (start-up relocalization failed, odometry broke,
    or global registration was rejected too long); stop and relocalize.
    """

    OK = "ok"
    DEGRADED = "degraded"
    LOST = "lost"


@dataclass(frozen=True)
class LocalizerState:
    """One localizer output.

    Attributes:
        t_s: Time of the estimate (s), that of the sensor frame.
        world_from_rover: Estimated pose of R in G.
        health: See LocalizerHealth.
        fitness: Fraction (0..1) of the latest registration's points within the inlier
            distance of the target (1.0 for ground truth).
        inlier_rmse_m: RMS distance of those inliers (m); 0.0 for ground truth.
        degenerate: The latest registration was poorly constrained in some direction.
        detail: Why the health is what it is, for logs and the console.
        stats: JSON-able counters (keyframes, registrations, timings in ms).
    """

    t_s: float
    world_from_rover: Pose
    health: LocalizerHealth
    fitness: float
    inlier_rmse_m: float
    degenerate: bool = False
    detail: str = ""
    stats: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        return {"t_s": self.t_s, "world_from_rover": self.world_from_rover.to_dict(),
                "health": self.health.value, "fitness": self.fitness,
                "inlier_rmse_m": self.inlier_rmse_m, "degenerate": self.degenerate,
                "detail": self.detail, "stats": dict(self.stats)}


@runtime_checkable
class Localizer(Protocol):
    """Anything that turns sensor frames into a pose estimate."""

    def update(self, frame: SensorFrame) -> LocalizerState: ...

    def local_map(self) -> TerrainMap | None: ...
