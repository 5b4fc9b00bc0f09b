"""The simulated world of a mission: the generated site, its cached map and the SimRover.

:func:`open_sim_world` is the simulator's :data:`server.mission.WorldFactory`: the mission
layer (``server.mission.run_mission``) asks it for a world and drives the rover it returns.
It holds no autonomy policy: what to load follows the :class:`WorldRequest`.
Frames: poses are R in G (z up); units SI.
"""

from __future__ import annotations

from typing import Any

from server.autonomy.rover_io import GroundTruth
from server.autonomy.rover_spec import RoverSpec
from server.mission.world import WorldRequest
from server.sim.sim_rover import SimRover
from server.sim.site import Site
from server.sim.site_map import load_or_build_site_map
from server.sim.sites import generate_site


class SimWorld:
    """A generated site with a SimRover at the site's start (see :class:`MissionWorld`).

    Args:
        site: The generated site.
        rover: The rover standing on it.
        global_map: The site's prior map, or None.
    """

    def __init__(self, site: Site, rover: SimRover, global_map: Any) -> None:
        self.site = site
        self.rover = rover
        self.global_map = global_map
        self.start = rover.start
        self.suggested_goals: list[tuple[float, float]] | None = None if site.mission is None \
            else [(float(g[0]), float(g[1])) for g in site.mission.goals]

    def truth(self) -> GroundTruth:
        return self.rover.truth()

    def truth_summary(self) -> dict[str, Any]:
        """``truth_collapses``: the fragile patches that really broke (t_s, patch, x, y, load)."""
        return {"truth_collapses": [
            {"t_s": float(c.t_s), "patch": int(c.patch_index), "x": float(c.x),
             "y": float(c.y), "load_n": float(c.load_n)} for c in self.rover.collapses]}

    def hub_touching(self) -> bool:
        """Whether a fork or hub touches the terrain now (``server.mission.failure_truth``)."""
        return bool(self.rover.hub_contacts().any())

    def operator_reset(self, x: float, y: float, yaw: float) -> None:
        """The operator's hook (``server.mission.intervention.OperatorReset``): lift the
        rover, set it down at (x, y, yaw) in G and let it settle."""
        self.rover.place(x, y, yaw)

    def close(self) -> None:
        self.rover.close()


def open_sim_world(request: WorldRequest, spec: RoverSpec) -> SimWorld:
    """Generate the site, load (or build and cache) its map if asked, place the rover."""
    site = generate_site(request.site_id, request.seed, request.size_m)
    global_map = load_or_build_site_map(request.site_id, request.seed, request.size_m) \
        if request.global_map else None
    start = site.mission.start if site.mission is not None else \
        (request.size_m / 2, request.size_m / 2, 0.0)
    rover = SimRover(site, spec, start=start, seed=request.seed, lidar=request.lidar)
    return SimWorld(site, rover, global_map)
