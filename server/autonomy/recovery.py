"""Recovery from snags (paper V, future work): back away along the executed track, then
mark the spot as a keep-out hazard so the replanned path avoids it.

Frames: everything in the world frame G (z up), metres, radians. The keep-out is written
into a copy of the map as a solid vertical pillar (signed distance < 0), so any planner
whose validity check reads the map's SDF (settle: wheel contacts, body collision) treats
the spot as an obstacle, with no change to the planner's API.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.keep_out_grid import check_keep_out, write_pillars
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.thermal_hold import ThermalHoldParams
from server.autonomy.transforms import Pose, wrap_angle

OCCUPIED_STATE = 2  # TerrainMap voxel state OCCUPIED (see INTERFACES.md)


@dataclass(frozen=True)
class KeepOut:
    """A keep-out hazard: a vertical cylinder in G.

    Attributes:
        x, y: Centre (m).
        radius_m: Cylinder radius (m).
        z_top_m: Top of the pillar in G (m); it extends down through the terrain.
        kind: The failure kind that produced it (e.g. "hub_snag").
    """

    x: float
    y: float
    radius_m: float
    z_top_m: float
    kind: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"x": self.x, "y": self.y, "radius_m": self.radius_m, "z_top_m": self.z_top_m,
                "kind": self.kind}


def apply_keep_outs(terrain_map: Any, keep_outs: Sequence[KeepOut]) -> Any:
    """Return a copy of a TerrainMap with each keep-out pillar merged into its SDF.

    The merged field is min(sdf, d_pillar) with d_pillar the (approximate) signed distance
    to the capped cylinder, max(rho - r, z - z_top); voxels inside become OCCUPIED. Only
    the voxels within truncation of each pillar are touched. The input map is unchanged.

    Args:
        terrain_map: A TerrainMap (fields resolution_m, origin, sdf, state, truncation_m).
        keep_outs: Hazards to add; an empty sequence returns the map itself.
    """
    if not keep_outs:
        return terrain_map
    for k in keep_outs:
        check_keep_out(k)
    out = copy.copy(terrain_map)
    out.sdf = terrain_map.sdf.copy()
    out.state = terrain_map.state.copy()
    origin = np.asarray(terrain_map.origin, dtype=float)
    write_pillars(out.sdf, out.state, 0, 0, keep_outs, origin, float(terrain_map.resolution_m),
                  float(terrain_map.truncation_m), out.sdf.shape[:2], OCCUPIED_STATE)
    meta = dict(getattr(terrain_map, "metadata", {}) or {})
    meta["keep_outs"] = [k.to_dict() for k in keep_outs]
    meta.pop("cache_dir", None)  # the copy's layers are not the cached map's (stand_layer.npz)
    out.metadata = meta
    return out


@dataclass(frozen=True)
class RecoveryParams:
    """Tuning of the recovery behaviour.

    Attributes:
        enabled: Recovery on (default) or off (every snag ends the trial).
        max_recoveries: Bounded retries per mission; one more snag then ends the trial.
        stop_s: Time to stand still after the event before backing away (s).
        backoff_m: Shortest distance to reverse along the executed track (m); a longer one
            is driven when the new keep-out would otherwise lie inside the circle the
            wheels sweep in a turn on the spot (``backoff_for_turn_m``).
        max_backoff_m: Longest back-off (m).
        min_backoff_m: A back-off that times out after at least this much displacement
            still counts: the replan starts from there (a rover wedged on a ridge's tip
            backed 0.27 m in 30 s on site 3, and the trial used to end there) (m).
        backoff_speed_mps: Reverse speed (m/s).
        backoff_timeout_s: Backing away fails if it takes longer than this, or than twice
            the back-off distance at backoff_speed_mps if that is longer (s).
        berth_m: Keep-out radius beyond the wheel and its hub: the pillar at the offending
            wheel has radius wheel_radius_m + hub_length_m + berth_m (RoverSpec), so the
            replanned wheel keeps about a wheel diameter clear of the spot (m).
        repeat_within_m: A new event this close to an earlier keep-out is a repeat snag...
        repeat_growth: ...and its keep-out's radius is the nearest earlier one's times this.
        max_keep_out_radius_m: Largest keep-out radius (m).
        keep_out_height_m: Pillar top above the rover frame's z after backing off (m).
        lookahead_m: Pursuit look-ahead along the reversed track (m).
        turn_margin_m: Clearance between the swept turning circle and the keep-out (m).
        max_extra_backoffs: When no path is found from where a back-off ended, back away
            another backoff_m along the track and replan, up to this many times per event
            (a rover straddling a ridge's tip found no path from there on site 3).
        backoff_stall_s: A back-off whose displacement has not grown by 2 cm for this
            long ends there (a wedged rover reversing on for 40 s overheated a hip motor
            on site 3) (s).
        clear_margin_m: Each plan sees every keep-out shrunk to keep this gap to the rover
            where it stands (``clear_of_rover``; stored keep-outs keep their size) (m)...
        min_keep_out_radius_m: ...or dropped if it would be smaller than this (m).
        thermal_hold: Stop and cool before a winding passes its limit
            (``server.autonomy.thermal_hold``).
    """

    enabled: bool = True
    max_recoveries: int = 6
    stop_s: float = 1.0
    backoff_m: float = 1.2
    max_backoff_m: float = 2.5
    min_backoff_m: float = 0.2
    backoff_speed_mps: float = 0.08
    backoff_timeout_s: float = 30.0
    berth_m: float = 0.30
    repeat_within_m: float = 1.5
    repeat_growth: float = 1.6
    max_keep_out_radius_m: float = 0.9
    keep_out_height_m: float = 1.0
    lookahead_m: float = 0.30
    turn_margin_m: float = 0.10
    max_extra_backoffs: int = 2
    backoff_stall_s: float = 6.0
    clear_margin_m: float = 0.10
    min_keep_out_radius_m: float = 0.10
    thermal_hold: ThermalHoldParams = field(default_factory=ThermalHoldParams)

    def validate(self) -> None:
        self.thermal_hold.validate()
        if self.max_recoveries < 0 or self.max_extra_backoffs < 0:
            raise InvalidInput("max_recoveries and max_extra_backoffs must be >= 0, got "
                               f"{self.max_recoveries}, {self.max_extra_backoffs}")
        for name in ("backoff_m", "max_backoff_m", "min_backoff_m", "backoff_speed_mps",
                     "backoff_timeout_s", "berth_m", "repeat_within_m", "repeat_growth",
                     "max_keep_out_radius_m", "keep_out_height_m", "lookahead_m",
                     "backoff_stall_s", "clear_margin_m", "min_keep_out_radius_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidInput(f"RecoveryParams.{name} must be finite and > 0, got {v}")
        if self.stop_s < 0 or self.turn_margin_m < 0:
            raise InvalidInput("RecoveryParams.stop_s and turn_margin_m must be >= 0, got "
                               f"{self.stop_s}, {self.turn_margin_m}")
        if self.max_backoff_m < self.backoff_m or self.min_backoff_m > self.backoff_m:
            raise InvalidInput("RecoveryParams needs min_backoff_m <= backoff_m <= max_backoff_m, "
                               f"got {self.min_backoff_m}, {self.backoff_m}, {self.max_backoff_m}")


def turn_sweep_radius_m(spec: RoverSpec) -> float:
    """Radius (m) of the circle round R that the wheels sweep in a turn on the spot."""
    return float(np.max(np.linalg.norm(spec.footprint_array, axis=1))) + spec.wheel_radius_m


def keep_out_at_wheel(spec: RoverSpec, params: RecoveryParams, event_pose: Pose, wheel: int,
                      vx_mps: float, wz_rad_s: float, z_top_m: float, kind: str,
                      earlier: Sequence[KeepOut] = ()) -> KeepOut:
    """The keep-out for one event: a pillar just ahead of the offending wheel.

    The wheel's contact is its footprint point (RoverSpec) at the rover pose of the event;
    the pillar's centre lies one wheel radius further along that wheel's direction of
    travel (from the commanded twist: a turn on the spot moves a wheel sideways), where
    the obstacle touched it. Its radius is wheel + hub + berth, grown by repeat_growth
    over the nearest earlier keep-out within repeat_within_m (a repeat snag at one spot:
    the replan passed too close), capped at max_keep_out_radius_m.

    Args:
        spec: Rover geometry.
        params: Recovery tuning.
        event_pose: world_from_rover at the event (G).
        wheel: Offending limb 0-3, or -1 (unknown): then the pillar goes ahead of the
            leading axle's midpoint.
        vx_mps, wz_rad_s: Commanded body twist at the event.
        z_top_m: Top of the pillar in G (m).
        kind: Failure kind, recorded on the keep-out.
        earlier: Keep-outs already placed this mission.
    """
    fp = spec.footprint_array
    forward = vx_mps >= 0.0
    if 0 <= wheel < 4:
        p = fp[wheel]
    else:  # midpoint of the leading axle
        lead = fp[:, 0] > 0 if forward else fp[:, 0] < 0
        p = fp[lead].mean(axis=0)
    v = np.array([vx_mps - wz_rad_s * p[1], wz_rad_s * p[0]])
    if float(np.linalg.norm(v)) < 1e-6:
        v = np.array([1.0 if forward else -1.0, 0.0])
    v = v / np.linalg.norm(v)
    c_r = p + spec.wheel_radius_m * v
    cy, sy = math.cos(event_pose.yaw), math.sin(event_pose.yaw)
    cx = event_pose.x + cy * c_r[0] - sy * c_r[1]
    cyy = event_pose.y + sy * c_r[0] + cy * c_r[1]
    radius = spec.wheel_radius_m + spec.hub_length_m + params.berth_m
    near = [k for k in earlier if math.hypot(k.x - cx, k.y - cyy) <= params.repeat_within_m]
    if near:
        nearest = min(near, key=lambda k: math.hypot(k.x - cx, k.y - cyy))
        radius = max(radius, params.repeat_growth * nearest.radius_m)
    radius = min(radius, params.max_keep_out_radius_m)
    return KeepOut(float(cx), float(cyy), float(radius), float(z_top_m), kind)


def clear_of_rover(spec: RoverSpec, keep_out: KeepOut, pose: Pose, margin_m: float,
                   min_radius_m: float) -> KeepOut | None:
    """The keep-out as a plan from ``pose`` sees it: shrunk so the rover there lies outside.

    The navigator stores keep-outs at full size and applies this to each at every plan. A
    repeat snag grows the keep-out (``repeat_growth``), and a back-off that stalls ends
    close to the spot, so the pillar could swallow the rover itself; the replan then starts
    inside an obstacle and finds no path (site 3, seed 11: the rover stood 0.69 m from the
    centre of a 0.9 m pillar). The rover is taken as the rectangle of its wheel footprint
    grown by a wheel radius (and the hub, sideways); the pillar's edge keeps ``margin_m``
    from it. A pillar that would have to shrink below ``min_radius_m`` is dropped (None):
    its spot lies under the rover, which stands there, and a pillar under the wheels makes
    the start pose unsettleable (site 3, seed 7).

    Args:
        spec: Rover geometry.
        keep_out: The pillar to place (G, m).
        pose: world_from_rover where the plan starts (G).
        margin_m: Gap between the pillar and the rover's outline (m).
        min_radius_m: Smallest radius kept (m).

    Returns:
        The keep-out (itself if it already clears the rover), or None.
    """
    fp = spec.footprint_array
    ax = float(np.max(np.abs(fp[:, 0]))) + spec.wheel_radius_m
    ay = float(np.max(np.abs(fp[:, 1]))) + spec.wheel_radius_m + spec.hub_length_m
    cy, sy = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = keep_out.x - pose.x, keep_out.y - pose.y
    px, py = cy * dx + sy * dy, -sy * dx + cy * dy
    gap = math.hypot(max(abs(px) - ax, 0.0), max(abs(py) - ay, 0.0)) - margin_m
    if gap >= keep_out.radius_m:
        return keep_out
    if gap < min_radius_m:
        return None
    return replace(keep_out, radius_m=float(gap))


def backoff_for_turn_m(spec: RoverSpec, params: RecoveryParams, event_pose: Pose,
                       keep_out: KeepOut) -> float:
    """Back-off distance (m) after which a turn on the spot clears the keep-out.

    Backing straight along -x_R by b (BackAway stops at 90 % of it) moves the pillar to
    (px + 0.9 b, py) in R; the pillar's edge must then lie turn_margin_m outside the
    swept circle. Clipped to [backoff_m, max_backoff_m].
    """
    cy, sy = math.cos(event_pose.yaw), math.sin(event_pose.yaw)
    dx, dy = keep_out.x - event_pose.x, keep_out.y - event_pose.y
    px, py = cy * dx + sy * dy, -sy * dx + cy * dy
    need = turn_sweep_radius_m(spec) + params.turn_margin_m + keep_out.radius_m
    b = 0.0 if abs(py) >= need else (math.sqrt(need * need - py * py) - px) / 0.9
    return float(min(max(b, params.backoff_m), params.max_backoff_m))


def reverse_track(track_xy: np.ndarray, start_pose: Pose, length_m: float) -> np.ndarray:
    """The executed track walked backwards from the rover to length_m (m) away, (K, 2) in G.

    Starts at the rover's xy and follows the track points newest first, keeping only points
    farther from the rover than every point kept before (the jitter of a stalled rover
    zig-zags the newest track, and walking it would end the back-off a few cm away); it
    ends exactly length_m from the rover. A track that never gets that far is extended
    straight behind the rover's last kept point.
    """
    start = np.array([start_pose.x, start_pose.y])
    kept = [start]
    best = 0.0
    for q in np.asarray(track_xy, dtype=float).reshape(-1, 2)[::-1]:
        d = float(np.linalg.norm(q - start))
        if d <= best:
            continue
        if d >= length_m:
            a = kept[-1]
            # The point on segment a -> q at distance length_m from the start.
            u = q - a
            b = float(a @ u - start @ u)
            c = float((a - start) @ (a - start)) - length_m ** 2
            uu = float(u @ u)
            f = (-b + math.sqrt(max(b * b - uu * c, 0.0))) / max(uu, 1e-12)
            kept.append(a + min(max(f, 0.0), 1.0) * u)
            return np.vstack(kept)
        kept.append(q)
        best = d
    behind = np.array([math.cos(start_pose.yaw), math.sin(start_pose.yaw)])
    return np.vstack([*kept, kept[-1] - (length_m - best) * behind])


class BackAway:
    """Reverse along the executed track (newest point first) for distance_m.

    Built from the executed xy track at the moment of the event; update() returns the
    body twist (vx < 0 reverses along -x_R) and whether backing is finished or failed.
    """

    def __init__(self, track_xy: np.ndarray, start_pose: Pose, t_s: float,
                 params: RecoveryParams, turn_rate_rad_s: float,
                 distance_m: float | None = None) -> None:
        self.distance_m = params.backoff_m if distance_m is None else float(distance_m)
        self.timeout_s = max(params.backoff_timeout_s,
                             2.0 * self.distance_m / params.backoff_speed_mps)
        self.path_xy = reverse_track(track_xy, start_pose, self.distance_m)
        self.params = params
        self.turn_rate_rad_s = turn_rate_rad_s
        self.start_xy = np.array([start_pose.x, start_pose.y])
        self.t0_s = t_s
        self.displacement_m = 0.0
        self._best_m = 0.0
        self._best_t_s = t_s

    def shift_clock(self, held_s: float) -> None:
        """Move the timeout and stall clocks on by held_s (s) the rover stood still."""
        self.t0_s += held_s
        self._best_t_s += held_s

    def update(self, pose: Pose, t_s: float) -> tuple[float, float, str]:
        """Twist (vx_mps, wz_rad_s) and status "backing" | "done" | "failed".

        A timeout, or no gain in displacement for params.backoff_stall_s, ends it: "done"
        after at least params.min_backoff_m of displacement (the rover got clear enough to
        replan from there), else "failed".
        """
        xy = np.array([pose.x, pose.y])
        # Net displacement from the snag (robust to pose jitter, unlike summed steps).
        self.displacement_m = float(np.linalg.norm(xy - self.start_xy))
        if self.displacement_m >= 0.9 * self.distance_m or \
                np.linalg.norm(xy - self.path_xy[-1]) < 0.1:
            return 0.0, 0.0, "done"
        if self.displacement_m > self._best_m + 0.02:
            self._best_m, self._best_t_s = self.displacement_m, t_s
        if t_s - self.t0_s > self.timeout_s or t_s - self._best_t_s > self.params.backoff_stall_s:
            return 0.0, 0.0, "done" if self.displacement_m >= self.params.min_backoff_m \
                else "failed"
        # Look-ahead: the first track point at least lookahead_m away, past the closest.
        d = np.linalg.norm(self.path_xy - xy, axis=1)
        i = int(np.argmin(d))
        ahead = np.nonzero(d[i:] >= self.params.lookahead_m)[0]
        target = self.path_xy[i + int(ahead[0])] if len(ahead) else self.path_xy[-1]
        rel = target - xy
        # The rear (-x_R) should face the target: heading error of yaw + pi.
        err = float(wrap_angle(math.atan2(rel[1], rel[0]) - (pose.yaw + math.pi)))
        wz = float(np.clip(1.0 * err, -self.turn_rate_rad_s, self.turn_rate_rad_s))
        vx = -self.params.backoff_speed_mps * (1.0 if abs(err) < math.radians(30) else 0.3)
        return vx, wz, "backing"
