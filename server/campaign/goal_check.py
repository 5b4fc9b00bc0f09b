"""Goals that can be reached: every drawn goal is checked to connect to its start.

Two table1 trials drove 0.0 m toward goals no motion could reach, and counted as
disengagements. So a trial's drawn goals (``server.sim.sites.goals.pick_goals``) are checked
before it runs, and redrawn from the same seeded rng until they connect:

1. a fast necessary condition: the map's stand layer (``planner.stand_layer``) puts the
   start and each goal in one 8-connected region of cells where the rover stands;
2. the proof: a chain of valid motions on the planner-independent traversability graph
   (``planner.traversability``: settled grid poses, drive and turn edges checked by the
   planner's ``MotionChecker``, so steps and faces the wheels cannot climb cut them),
   searched by ``planner.lattice_seed`` from the start pose (or the previous goal) to the
   goal at any settleable yaw. No OMPL planner runs.

The check runs on the site's survey map (what a global-map trial plans on) with both
mobility modes allowed (``modes=2``): it asks whether the rover can get there, not whether
one configuration's planner will; so every cell of a replicate keeps the same goals.
Frames: G, metres, radians.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.mode_policy import ModePolicy
from server.autonomy.planner.endpoints import nearest_settleable
from server.autonomy.planner.lattice_seed import LatticeGraphs, lattice_seed
from server.autonomy.planner.motion import MotionChecker, MotionConfig
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.stand_layer import stand_layer_for
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.settle import Settler
from server.sim.sites.goals import pick_goals
from server.sim.sites.missions import extend_legs

MAX_REDRAWS = 20
"""Draws after the first before a trial's goals are given up (the trial is an error)."""
CHECK_MODES = 2
"""Mobility modes the check allows: both (the rover's reach, not one cell's policy)."""

XY = tuple[float, float]
State = tuple[float, float, float]


@dataclass(frozen=True)
class GoalDraw:
    """The goals a trial drives, and what it took to draw them.

    Attributes:
        goals: The accepted goals (x, y) in G (m), in visiting order.
        redraws: Draws rejected before them (0: the first draw connected).
        rejected: Per rejected draw: the goal, its leg (0: from the start) and why (the
            stand layer, no motion chain, or no settleable heading at the goal).
        check_s: Wall time of the checks (s).
    """

    goals: tuple[XY, ...]
    redraws: int
    rejected: list[dict[str, Any]] = field(default_factory=list)
    check_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"goals": [list(g) for g in self.goals], "redraws": self.redraws,
                "rejected": self.rejected, "check_s": round(self.check_s, 3)}


class GoalChecker:
    """Checks legs start -> goal on one map (keeps its settler, layer and graphs).

    Args:
        terrain_map: The site's survey map.
        spec: The rover.
    """

    def __init__(self, terrain_map: Any, spec: RoverSpec = DEFAULT_SPEC) -> None:
        self.settler = Settler(terrain_map, spec)
        lk = self.settler.lookup
        self.bounds_xy = ((float(lk.bounds_min[0]), float(lk.bounds_min[1])),
                          (float(lk.bounds_max[0]), float(lk.bounds_max[1])))
        self.validity = StateValidity(self.settler, CHECK_MODES)
        self.checker = MotionChecker(self.settler, CHECK_MODES, MotionConfig())
        self.layer = stand_layer_for(self.settler)
        self.graphs = LatticeGraphs(max_graphs=2)

    def arrival_state(self, a: XY, b: XY) -> State | None:
        """A settleable pose at b, heading as near the a -> b direction as one settles."""
        yaw0 = math.atan2(b[1] - a[1], b[0] - a[0])
        yaws = yaw0 + np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        yaws = np.asarray((yaws + np.pi) % (2 * np.pi) - np.pi, dtype=float)
        order = np.argsort(np.abs(np.asarray((yaws - yaw0 + np.pi) % (2 * np.pi) - np.pi)),
                           kind="stable")
        ok = self.validity.verdicts(np.full(yaws.size, b[0]), np.full(yaws.size, b[1]), yaws)
        for k in order:
            if ok[k]:
                return (float(b[0]), float(b[1]), float(yaws[k]))
        return None

    def leg(self, start: State, goal: XY) -> str | None:
        """None when ``goal`` connects to ``start``, else why not."""
        if not self.layer.connected((start[0], start[1]), goal, ModePolicy.BOTH):
            return "stand layer: start and goal in different regions of standable ground"
        yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
        chain = lattice_seed(self.validity, self.checker, start, (goal[0], goal[1], yaw),
                             self.bounds_xy, graphs=self.graphs, free_goal_yaw=True)
        return None if chain is not None else \
            "no motion chain on the traversability graph (steps or faces cut every way)"


def draw_connected_goals(site: Any, terrain_map: Any, rng: np.random.Generator, count: int,
                         leg_min_m: float, leg_max_m: float, spec: RoverSpec = DEFAULT_SPEC,
                         max_redraws: int = MAX_REDRAWS) -> GoalDraw:
    """``count`` goals drawn leg by leg as ``pick_goals`` draws them, each redrawn until its
    leg connects.

    Goal i is drawn from the end of leg i - 1 (``extend_legs``, the rule ``pick_goals``
    uses) and redrawn from the same rng until it connects; only then is goal i + 1 drawn.
    So a single-goal and a multi-goal trial of one seed share their first goal, and the
    first draw of a single-goal trial is the goal ``pick_goals`` gave before the check.

    Args:
        site: The generated site (its mission start and drivable ground).
        terrain_map: Its survey map.
        rng: The trial's goal rng (the redraws continue its stream: deterministic).
        count, leg_min_m, leg_max_m: As ``pick_goals``.
        max_redraws: Rejected draws allowed in all before giving up.

    Raises:
        InvalidInput: no connected draw within ``max_redraws`` redraws (the message lists
            why the draws were rejected), bad arguments, or no ground to draw from.
    """
    if site.mission is None or getattr(site, "drivable_xy", None) is None:
        raise InvalidInput(f"site {site.site_id} seed {site.seed} has no start or drivable "
                           "ground to check goals from: give explicit goals")
    if count < 1 or not (0.0 < leg_min_m <= leg_max_m):
        pick_goals(site, rng, count, leg_min_m, leg_max_m)  # raises the argument's error
    t0 = time.perf_counter()
    check = GoalChecker(terrain_map, spec)
    sx, sy, syaw = (float(v) for v in site.mission.start)
    here: State | None = (sx, sy, syaw)
    if not bool(check.validity.verdicts(np.array([sx]), np.array([sy]), np.array([syaw]))[0]):
        # the mission plans from the nearest settleable pose within 1 m then (make_plan_fn)
        here = nearest_settleable(check.validity, sx, sy, search_radius_m=1.0)
    if here is None:
        raise InvalidInput(f"site {site.site_id} seed {site.seed}: the start ({sx:.2f}, "
                           f"{sy:.2f}) m settles nowhere within 1 m: no goal can connect")
    xy = np.asarray(site.drivable_xy, dtype=np.float64)
    pts = [np.array([sx, sy])]
    rejected: list[dict[str, Any]] = []
    while len(pts) <= count:
        grown = extend_legs(rng, xy, pts, 1, leg_min_m, leg_max_m)
        if len(grown) == len(pts):
            raise InvalidInput(
                f"site {site.site_id} seed {site.seed}: no drivable point lies {leg_min_m}-"
                f"{leg_max_m} m from ({pts[-1][0]:.1f}, {pts[-1][1]:.1f}) m for goal "
                f"{len(pts)}: widen the leg range or give explicit goals")
        g = (round(float(grown[-1][0]), 3), round(float(grown[-1][1]), 3))
        why = check.leg(here, g)
        arrive = check.arrival_state((here[0], here[1]), g) if why is None else None
        if why is None and arrive is None:
            why = "the goal settles at no heading"
        if why is None and arrive is not None:
            pts.append(np.array(g))
            here = arrive
            continue
        rejected.append({"goal": list(g), "leg": len(pts) - 1, "reason": why})
        if len(rejected) > max_redraws:
            reasons = "; ".join(f"{r['goal']}: {r['reason']}" for r in rejected[:4])
            raise InvalidInput(
                f"site {site.site_id} seed {site.seed}: none of {len(rejected)} drawn goals "
                f"connects to its start ({reasons}{' ...' if len(rejected) > 4 else ''}): "
                "widen leg_m, or give explicit goals")
    goals = tuple((float(p[0]), float(p[1])) for p in pts[1:])
    return GoalDraw(goals, len(rejected), rejected, time.perf_counter() - t0)
