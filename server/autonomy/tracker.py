"""Path tracker of paper III-B: a steer / drive / waypoint-reached state machine.

Input is the estimated pose of R in G; output is a body twist (forward speed along x_R,
yaw rate about z) plus the mobility mode and body-height window of the segment being
driven, for the MobilityController. Only the x, y of waypoints are tracked (the planner's
z, roll and pitch follow from the terrain); yaw in the world frame G about z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.path import Mode, PlannedPath
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose, wrap_angle


class TrackerState(str, Enum):  # noqa: UP042 (JSON-friendly values)
    STEER = "steer"
    DRIVE = "drive"
    REACHED = "reached"
    DONE = "done"


@dataclass(frozen=True)
class TrackerParams:
    """Tuning of the tracker.

    Attributes:
        yaw_error_threshold_rad: While driving, a heading error to the waypoint above this
            sends the tracker back to STEER (paper III-B).
        waypoint_tolerance_m: R within this xy distance of a waypoint reaches it.
        steer_tolerance_rad: STEER ends once x_R points at the waypoint within this.
        min_waypoint_spacing_m: Path poses closer than this to the previous kept waypoint
            are merged (the planner's poses are dense; the last pose is always kept).
        speed_mps: Forward speed while driving; None = spec.drive_speed_nominal_mps.
        turn_rate_rad_s: Yaw rate of a turn on the spot; None = spec.turn_rate_rad_s.
        heading_gain_per_s: Yaw-rate feedback on heading error while driving (1/s);
            0 is the paper's pure drive-straight behaviour.
        steer_gain_per_s: Proportional gain of the turn on the spot (1/s), capped at
            turn_rate_rad_s; slows the turn near alignment so it does not overshoot.
        pass_margin_m: A waypoint also counts as reached once R has passed it (along the
            segment direction) with a cross-track error below this; avoids turning back.
    """

    yaw_error_threshold_rad: float = math.radians(20.0)
    waypoint_tolerance_m: float = 0.15
    steer_tolerance_rad: float = math.radians(4.0)
    min_waypoint_spacing_m: float = 0.30
    speed_mps: float | None = None
    turn_rate_rad_s: float | None = None
    heading_gain_per_s: float = 0.5
    steer_gain_per_s: float = 1.5
    pass_margin_m: float = 0.40

    def validate(self) -> None:
        for name in ("yaw_error_threshold_rad", "waypoint_tolerance_m", "steer_tolerance_rad",
                     "steer_gain_per_s", "pass_margin_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidInput(f"TrackerParams.{name} must be finite and > 0, got {v}")
        if self.steer_tolerance_rad >= self.yaw_error_threshold_rad:
            raise InvalidInput("steer_tolerance_rad must be below yaw_error_threshold_rad, "
                               "else the tracker would switch between steer and drive forever")
        if self.min_waypoint_spacing_m < 0 or self.heading_gain_per_s < 0:
            raise InvalidInput("min_waypoint_spacing_m and heading_gain_per_s must be >= 0")
        for name in ("speed_mps", "turn_rate_rad_s"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise InvalidInput(f"TrackerParams.{name} must be None or > 0, got {v}")


@dataclass(frozen=True)
class TrackerCommand:
    """One tracker output.

    Attributes:
        vx_mps: Forward speed along x_R (m/s).
        wz_rad_s: Yaw rate about z (rad/s), positive counter-clockwise.
        mode: Mobility mode of the segment.
        body_z_window: (min, max) safe height of R above the mean wheel contact (m) at the
            nearest path pose, i.e. the planned window (body_z_min_m, body_z_max_m in G)
            minus the mean planned contact z, as the MobilityController takes it.
        state: Tracker state after this update.
        waypoint_index: Index into the path's poses of the waypoint being tracked.
        nearest_index: Index of the path pose nearest R (for planned-vs-executed plots).
        heading_error_rad: Bearing of the waypoint in R (rad).
        distance_to_waypoint_m: xy distance from R to the waypoint (m).
    """

    vx_mps: float
    wz_rad_s: float
    mode: Mode
    body_z_window: tuple[float, float] | None
    state: TrackerState
    waypoint_index: int
    nearest_index: int
    heading_error_rad: float
    distance_to_waypoint_m: float

    @property
    def done(self) -> bool:
        return self.state is TrackerState.DONE


def select_waypoints(xy: np.ndarray, min_spacing_m: float) -> list[int]:
    """Indices of path poses kept as waypoints: skip those closer than min_spacing_m (xy)
    to the previously kept one; index 0 (the start) is dropped, the last pose is kept."""
    n = len(xy)
    if n == 0:
        return []
    keep: list[int] = []
    last = xy[0]
    for i in range(1, n):
        if np.linalg.norm(xy[i] - last) >= min_spacing_m:
            keep.append(i)
            last = xy[i]
    if not keep or keep[-1] != n - 1:
        if keep and np.linalg.norm(xy[n - 1] - xy[keep[-1]]) < min_spacing_m:
            keep[-1] = n - 1
        else:
            keep.append(n - 1)
    return keep


class PathTracker:
    """Steer / drive / reached state machine over a PlannedPath (paper III-B)."""

    def __init__(self, spec: RoverSpec, params: TrackerParams | None = None) -> None:
        self.spec = spec
        self.params = params or TrackerParams()
        self.params.validate()
        self.speed_mps = self.params.speed_mps or spec.drive_speed_nominal_mps
        self.turn_rate_rad_s = self.params.turn_rate_rad_s or spec.turn_rate_rad_s
        self._path: PlannedPath | None = None
        self._xy = np.zeros((0, 2))
        self._wps: list[int] = []
        self._k = 0
        self.state = TrackerState.DONE

    @property
    def path(self) -> PlannedPath | None:
        return self._path

    @property
    def path_xy(self) -> np.ndarray:
        """(N, 2) xy of the tracked path's poses in G (m), computed once per path."""
        return self._xy

    @property
    def waypoint_indices(self) -> list[int]:
        return list(self._wps)

    def set_path(self, path: PlannedPath) -> None:
        """Start tracking a new path from its first waypoint (after the start pose)."""
        if not path.poses:
            raise InvalidInput("cannot track an empty path: plan again or check the planner status")
        self._path = path
        self._xy = path.positions()[:, :2]
        self._wps = select_waypoints(self._xy, self.params.min_waypoint_spacing_m)
        self._k = 0
        self.state = TrackerState.STEER

    def clear(self) -> None:
        self._path = None
        self._wps = []
        self.state = TrackerState.DONE

    def _segment(self) -> tuple[int, int]:
        """Pose index range [lo, hi] of the current segment."""
        hi = self._wps[self._k]
        lo = self._wps[self._k - 1] if self._k > 0 else 0
        return lo, hi

    def _segment_mode_window(self, xy: np.ndarray) -> tuple[Mode, tuple[float, float], int]:
        assert self._path is not None
        lo, hi = self._segment()
        poses = self._path.poses[lo:hi + 1]
        mode = Mode.ACTIVE if any(p.mode is Mode.ACTIVE for p in poses) else Mode.PASSIVE
        near = lo + int(np.argmin(np.linalg.norm(self._xy[lo:hi + 1] - xy, axis=1)))
        p = self._path.poses[near]
        mean_z = float(np.mean(p.contacts_world[:, 2]))
        return mode, (float(p.body_z_min_m) - mean_z, float(p.body_z_max_m) - mean_z), near

    def _reached(self, xy: np.ndarray, target: np.ndarray, dist: float) -> bool:
        if dist <= self.params.waypoint_tolerance_m:
            return True
        lo, hi = self._segment()
        seg = self._xy[hi] - self._xy[lo]
        n = float(np.linalg.norm(seg))
        if n < 1e-9:
            return False
        u = seg / n
        rel = xy - target
        along = float(rel @ u)
        cross = abs(float(rel[0] * u[1] - rel[1] * u[0]))
        return along >= 0.0 and cross <= self.params.pass_margin_m

    def update(self, world_from_rover: Pose) -> TrackerCommand:
        """Advance the state machine for the current pose estimate and return the twist."""
        if self._path is None or self.state is TrackerState.DONE:
            return TrackerCommand(0.0, 0.0, Mode.PASSIVE, None, TrackerState.DONE,
                                  self._wps[-1] if self._wps else 0, 0, 0.0, 0.0)
        xy = np.array([world_from_rover.x, world_from_rover.y])
        yaw = world_from_rover.yaw
        p = self.params
        while True:
            target = self._xy[self._wps[self._k]]
            delta = target - xy
            dist = float(np.linalg.norm(delta))
            if self._reached(xy, target, dist):
                self.state = TrackerState.REACHED
                if self._k + 1 >= len(self._wps):
                    self.state = TrackerState.DONE
                    mode, window, near = self._segment_mode_window(xy)
                    return TrackerCommand(0.0, 0.0, mode, window, TrackerState.DONE,
                                          self._wps[self._k], near, 0.0, dist)
                self._k += 1
                self.state = TrackerState.STEER
                continue
            break
        err = float(wrap_angle(math.atan2(delta[1], delta[0]) - yaw))
        if self.state is TrackerState.DRIVE and abs(err) > p.yaw_error_threshold_rad:
            self.state = TrackerState.STEER
        if self.state is TrackerState.STEER and abs(err) <= p.steer_tolerance_rad:
            self.state = TrackerState.DRIVE
        mode, window, near = self._segment_mode_window(xy)
        if self.state is TrackerState.STEER:
            wz = float(np.clip(p.steer_gain_per_s * err, -self.turn_rate_rad_s,
                               self.turn_rate_rad_s))
            vx = 0.0
        else:
            vx = self.speed_mps
            wz = float(np.clip(p.heading_gain_per_s * err, -self.turn_rate_rad_s,
                               self.turn_rate_rad_s))
        return TrackerCommand(vx, wz, mode, window, self.state, self._wps[self._k], near, err,
                              dist)
