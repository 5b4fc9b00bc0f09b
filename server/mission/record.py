"""Per-tick record of a mission (truth, estimate, contacts, active plan) and its scoring.

Truth comes from the simulator and is used for metrics only. The wheel-contact RMSE pools,
for every tick where a plan was being tracked (steer or drive), the distance from each
executed contact to the planned contact track of the same wheel in the plan active then
(``server.autonomy.metrics.wheel_contact_rmse`` matching); ticks while planning, stopped
or backing away in a recovery are excluded.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from server.autonomy.metrics import TrialMetrics, compute_trial_metrics, point_to_polyline_distance
from server.autonomy.path import PlannedPath
from server.autonomy.rover_io import GroundTruth
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose
from server.mission.columns import Columns

TRACKING_PHASES = frozenset({"steer", "drive", "reached"})


class MissionRecord:
    """Accumulates one sample per control tick, as columns (``server.mission.columns``).

    The per-tick fields read as arrays: ``t_s`` (N,), ``truth_xyz`` (N, 3), ``truth_yaw``
    (N,), ``estimate_xyz`` (N, 3), ``contacts`` (N, 4, 3), ``plan_index`` (N,) (index into
    plans, -1 when not tracking), ``planned_wheel4_z`` (N,) (NaN when none); ``track`` is
    the list of truth Poses, built when asked for.
    """

    def __init__(self) -> None:
        f8 = np.float64
        self._cols = Columns({"t_s": ((), f8), "truth_xyz": ((3,), f8), "truth_q": ((4,), f8),
                              "truth_yaw": ((), f8), "estimate_xyz": ((3,), f8),
                              "contacts": ((4, 3), f8), "plan_index": ((), np.int64),
                              "planned_wheel4_z": ((), f8)})
        self._distance_m = 0.0  # running sum of the truth track's steps (m)

    def __len__(self) -> int:
        return len(self._cols)

    def add(self, truth: GroundTruth, estimate: Pose, phase: str, plans: list[PlannedPath],
            nearest_index: int) -> float | None:
        """Record one tick; returns the planned wheel-4 contact z at the nearest path pose."""
        pose = truth.world_from_rover
        xyz = pose.position
        if len(self._cols):
            self._distance_m += float(np.linalg.norm(xyz - self._cols.last("truth_xyz")))
        tracking = phase in TRACKING_PHASES and len(plans) > 0
        z4 = None
        if tracking and plans[-1].poses:
            i = min(max(nearest_index, 0), len(plans[-1].poses) - 1)
            z4 = float(plans[-1].poses[i].contacts_world[3, 2])
        self._cols.append(t_s=float(truth.t_s), truth_xyz=xyz,
                          truth_q=(pose.qw, pose.qx, pose.qy, pose.qz), truth_yaw=pose.yaw,
                          estimate_xyz=estimate.position, contacts=truth.contacts_world,
                          plan_index=len(plans) - 1 if tracking else -1,
                          planned_wheel4_z=np.nan if z4 is None else z4)
        return z4

    @property
    def t_s(self) -> np.ndarray:
        return self._cols.view("t_s")

    @property
    def truth_xyz(self) -> np.ndarray:
        return self._cols.view("truth_xyz")

    @property
    def truth_yaw(self) -> np.ndarray:
        return self._cols.view("truth_yaw")

    @property
    def estimate_xyz(self) -> np.ndarray:
        return self._cols.view("estimate_xyz")

    @property
    def contacts(self) -> np.ndarray:
        return self._cols.view("contacts")

    @property
    def plan_index(self) -> np.ndarray:
        return self._cols.view("plan_index")

    @property
    def planned_wheel4_z(self) -> np.ndarray:
        return self._cols.view("planned_wheel4_z")

    @property
    def track(self) -> list[Pose]:
        """Truth poses of R in G, one per tick (built on each call)."""
        xyz, q = self._cols.view("truth_xyz"), self._cols.view("truth_q")
        return [Pose(*map(float, p), *map(float, r)) for p, r in zip(xyz, q, strict=True)]

    def distance_m(self) -> float:
        """Distance driven so far along the truth track (m), kept as a running sum: the
        telemetry asks for it twice a second, and re-summing the whole track made each
        call O(ticks)."""
        return self._distance_m

    def contact_rmse(self, plans: list[PlannedPath]) -> float | None:
        """Pooled RMSE of executed vs planned (active plan, same wheel) contacts (m)."""
        idx = np.asarray(self.plan_index, dtype=int)
        if len(idx) == 0 or not np.any(idx >= 0):
            return None
        exe = self.contacts
        sq: list[np.ndarray] = []
        for k in np.unique(idx[idx >= 0]):
            planned = np.array([pp.contacts_world for pp in plans[int(k)].poses])
            if len(planned) == 0:
                continue
            sel = exe[idx == k]
            for w in range(4):
                sq.append(point_to_polyline_distance(sel[:, w], planned[:, w]) ** 2)
        if not sq:
            return None
        return float(np.sqrt(np.concatenate(sq).mean()))

    def metrics(self, spec: RoverSpec, plans: list[PlannedPath], energy_j: float,
                failures: int, recoveries: int, raw_events: int, plan_time_s: float,
                completed: bool) -> TrialMetrics:
        m = compute_trial_metrics(
            spec, self.t_s, self.truth_xyz, self.truth_yaw, None, None, energy_j, failures, recoveries,
            raw_events, plan_time_s, completed)
        m.rmse_wheel_contact_m = self.contact_rmse(plans)
        return m

    def trace(self) -> dict[str, Any]:
        """Arrays for figures (see server/campaign/mission_figures.py)."""
        return {
            "t_s": self.t_s.copy(),
            "truth_xyz": self.truth_xyz.copy(),
            "truth_yaw": self.truth_yaw.copy(),
            "estimate_xyz": self.estimate_xyz.copy(),
            "contacts": self.contacts.copy(),
            "planned_wheel4_z": self.planned_wheel4_z.copy(),
            "plan_index": self.plan_index.astype(int),
        }
