"""A planned path: SE(3) rover poses in G, each with a mobility mode and a body-height window.

This is what the planner returns and what the navigator, the API and the console consume.
All poses are ``world_from_rover`` (frame R in the world frame G, z up), metres and radians.
JSON uses named fields (``x, y, z, qw, qx, qy, qz``), never bare arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.transforms import Pose

PATH_STATUSES: tuple[str, ...] = ("exact", "approximate", "failed")


class Mode(str, Enum):  # noqa: UP042 (the contract in INTERFACES.md)
    """Mobility mode: limbs locked (passive) or actively articulated suspension (active)."""

    PASSIVE = "passive"
    ACTIVE = "active"


def _float(v: Any) -> float:
    """A float from JSON, where a non-finite one travels as null (NaN)."""
    return math.nan if v is None else float(v)


@dataclass
class PathPose:
    """One waypoint of a planned path.

    Attributes:
        pose: world_from_rover, the settled chassis pose (R in G).
        mode: Mobility mode chosen for this pose.
        body_z_min_m: Lowest safe chassis height (z of R's origin in G, m).
        body_z_max_m: Highest safe chassis height (z of R's origin in G, m).
        contacts_world: (4, 3) settled wheel contact points in G (m), limbs 1..4.
    """

    pose: Pose
    mode: Mode
    body_z_min_m: float
    body_z_max_m: float
    contacts_world: np.ndarray

    def __post_init__(self) -> None:
        self.contacts_world = np.asarray(self.contacts_world, dtype=float)
        if self.contacts_world.shape != (4, 3):
            raise InvalidInput(
                f"PathPose.contacts_world must have shape (4, 3), got {self.contacts_world.shape}"
            )
        self.mode = Mode(self.mode)

    @property
    def contact_spread_m(self) -> float:
        """Spread between the highest and lowest wheel contact (m)."""
        z = self.contacts_world[:, 2]
        return float(z.max() - z.min())

    def to_dict(self) -> dict[str, Any]:
        return {
            "pose": self.pose.to_dict(),
            "mode": self.mode.value,
            "body_z_min_m": float(self.body_z_min_m),
            "body_z_max_m": float(self.body_z_max_m),
            "contacts_world": [
                {"x": float(c[0]), "y": float(c[1]), "z": float(c[2])} for c in self.contacts_world
            ],
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> PathPose:
        contacts = np.array(
            [[float(c["x"]), float(c["y"]), float(c["z"])] for c in d["contacts_world"]]
        )
        return PathPose(
            pose=Pose.from_dict(d["pose"]),
            mode=Mode(d["mode"]),
            body_z_min_m=_float(d["body_z_min_m"]),
            body_z_max_m=_float(d["body_z_max_m"]),
            contacts_world=contacts,
        )


@dataclass
class PlannedPath:
    """The planner's answer for one query (all legs of a multi-goal query joined).

    Attributes:
        poses: Waypoints from start to final goal.
        status: "exact" (reached every goal), "approximate" (best partial path) or "failed".
        planner: Planner name (abitstar, bitstar, aitstar, eitstar, rrtstar, rrtconnect).
        cost: Mode-weighted path distance (m-equivalent; active metres count
            ``RoverSpec.active_suspension_cost_weight`` times).
        length_m: Euclidean 3-D length of the pose polyline (m).
        first_solution_s: Wall time to the first solution (s), None if none was found.
        plan_time_s: Total wall time spent planning (s).
        counters: states_sampled, motions_checked, settles (and possibly others).
        history: (t_s, cost) each time the best solution improved.
        reason: Why the path is not exact ("" when it is): which leg stopped short of
            which goal, after which budget, and what else was tried.
    """

    poses: list[PathPose]
    status: str
    planner: str
    cost: float
    length_m: float
    first_solution_s: float | None
    plan_time_s: float
    counters: dict[str, int] = field(default_factory=dict)
    history: list[tuple[float, float]] = field(default_factory=list)
    reason: str = ""

    def __post_init__(self) -> None:
        if self.status not in PATH_STATUSES:
            raise InvalidInput(f"PlannedPath.status must be one of {PATH_STATUSES}, got {self.status!r}")

    @property
    def ok(self) -> bool:
        """True when the path reaches every goal."""
        return self.status == "exact"

    def positions(self) -> np.ndarray:
        """(N, 3) chassis positions in G (m)."""
        return np.array([[p.pose.x, p.pose.y, p.pose.z] for p in self.poses]).reshape(-1, 3)

    def modes(self) -> list[Mode]:
        return [p.mode for p in self.poses]

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "planner": self.planner,
            "cost": float(self.cost),
            "length_m": float(self.length_m),
            "first_solution_s": None if self.first_solution_s is None else float(self.first_solution_s),
            "plan_time_s": float(self.plan_time_s),
            "counters": {k: int(v) for k, v in self.counters.items()},
            "history": [{"t_s": float(t), "cost": float(c)} for t, c in self.history],
            "poses": [p.to_dict() for p in self.poses],
            "reason": self.reason,
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> PlannedPath:
        fs = d.get("first_solution_s")
        return PlannedPath(
            poses=[PathPose.from_dict(p) for p in d.get("poses", [])],
            status=str(d["status"]),
            planner=str(d["planner"]),
            cost=_float(d["cost"]),
            length_m=_float(d["length_m"]),
            first_solution_s=None if fs is None else float(fs),
            plan_time_s=_float(d["plan_time_s"]),
            counters={k: int(v) for k, v in d.get("counters", {}).items()},
            history=[(_float(h["t_s"]), _float(h["cost"])) for h in d.get("history", [])],
            reason=str(d.get("reason", "")),
        )


def polyline_length_m(points: np.ndarray) -> float:
    """Sum of segment lengths of an (N, 3) polyline (m)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
