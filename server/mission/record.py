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

TRACKING_PHASES = frozenset({"steer", "drive", "reached"})


class MissionRecord:
    """Accumulates one sample per control tick."""

    def __init__(self) -> None:
        self.t_s: list[float] = []
        self.truth_xyz: list[np.ndarray] = []
        self.truth_yaw: list[float] = []
        self.estimate_xyz: list[np.ndarray] = []
        self.contacts: list[np.ndarray] = []
        self.plan_index: list[int] = []  # index into plans, -1 when not tracking
        self.planned_wheel4_z: list[float] = []
        self.track: list[Pose] = []
        self._distance_m = 0.0  # running sum of the truth track's steps (m)

    def add(self, truth: GroundTruth, estimate: Pose, phase: str, plans: list[PlannedPath],
            nearest_index: int) -> float | None:
        """Record one tick; returns the planned wheel-4 contact z at the nearest path pose."""
        pose = truth.world_from_rover
        self.t_s.append(float(truth.t_s))
        if self.truth_xyz:
            self._distance_m += float(np.linalg.norm(pose.position - self.truth_xyz[-1]))
        self.truth_xyz.append(pose.position)
        self.truth_yaw.append(pose.yaw)
        self.estimate_xyz.append(estimate.position)
        self.contacts.append(np.asarray(truth.contacts_world, dtype=float).copy())
        self.track.append(pose)
        tracking = phase in TRACKING_PHASES and len(plans) > 0
        self.plan_index.append(len(plans) - 1 if tracking else -1)
        z4 = None
        if tracking and plans[-1].poses:
            i = min(max(nearest_index, 0), len(plans[-1].poses) - 1)
            z4 = float(plans[-1].poses[i].contacts_world[3, 2])
        self.planned_wheel4_z.append(np.nan if z4 is None else z4)
        return z4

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
        exe = np.asarray(self.contacts)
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
            spec, np.asarray(self.t_s), np.asarray(self.truth_xyz).reshape(-1, 3),
            np.asarray(self.truth_yaw), None, None, energy_j, failures, recoveries,
            raw_events, plan_time_s, completed)
        m.rmse_wheel_contact_m = self.contact_rmse(plans)
        return m

    def trace(self) -> dict[str, Any]:
        """Arrays for figures (see server/campaign/mission_figures.py)."""
        return {
            "t_s": np.asarray(self.t_s),
            "truth_xyz": np.asarray(self.truth_xyz).reshape(-1, 3),
            "truth_yaw": np.asarray(self.truth_yaw),
            "estimate_xyz": np.asarray(self.estimate_xyz).reshape(-1, 3),
            "contacts": np.asarray(self.contacts).reshape(-1, 4, 3),
            "planned_wheel4_z": np.asarray(self.planned_wheel4_z, dtype=float),
            "plan_index": np.asarray(self.plan_index, dtype=int),
        }
