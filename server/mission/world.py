"""The world a mission runs in: a rover to drive, its start, the prior map and the truth.

The mission layer never builds the world itself. A :data:`WorldFactory` (the simulator's
``server.sim.mission_world.open_sim_world``, or one day a hardware bridge) receives a
:class:`WorldRequest` and returns a :class:`MissionWorld`. Truth is read only to score the
run (metrics, the MCAP log), never fed to the autonomy. Frames: poses are R in G (z up).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from server.autonomy.rover_io import GroundTruth, RoverIO
from server.autonomy.rover_spec import RoverSpec


@dataclass(frozen=True)
class WorldRequest:
    """What a mission needs from its world.

    Attributes:
        site_id, seed, size_m: The site (seed: terrain and sensor noise; size_m: side, m).
        lidar: The rover must scan (SLAM, a local-only map, or a run log).
        global_map: The prior site map must be loaded (a global-map plan or SLAM's
            registration target).
    """

    site_id: int
    seed: int
    size_m: float
    lidar: bool
    global_map: bool


class MissionWorld(Protocol):
    """One opened world; the mission closes it when it ends.

    Attributes:
        rover: The rover the Navigator drives.
        start: (x m, y m, yaw rad) of R in G where the rover stands.
        suggested_goals: The site's suggested goals (x, y) in G (m), or None.
        global_map: The prior TerrainMap, when requested, else None.
    """

    @property
    def rover(self) -> RoverIO: ...

    @property
    def start(self) -> tuple[float, float, float]: ...

    @property
    def suggested_goals(self) -> list[tuple[float, float]] | None: ...

    @property
    def global_map(self) -> Any: ...

    def truth(self) -> GroundTruth:
        """The rover's true pose and wheel contacts now (scoring only)."""
        ...

    def truth_summary(self) -> dict[str, Any]:
        """Scoring extras known only to the world (e.g. which fragile patches broke)."""
        ...

    def close(self) -> None: ...


WorldFactory = Callable[[WorldRequest, RoverSpec], MissionWorld]
"""Opens the world of one mission (site, map, rover) for a request."""
