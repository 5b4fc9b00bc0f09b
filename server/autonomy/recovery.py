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
from dataclasses import dataclass
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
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
    out = copy.copy(terrain_map)
    out.sdf = terrain_map.sdf.copy()
    out.state = terrain_map.state.copy()
    res = float(terrain_map.resolution_m)
    origin = np.asarray(terrain_map.origin, dtype=float)
    shape = np.asarray(terrain_map.sdf.shape)
    trunc = float(terrain_map.truncation_m)
    for k in keep_outs:
        if not (k.radius_m > 0 and math.isfinite(k.x) and math.isfinite(k.y)):
            raise InvalidInput(f"keep-out needs finite x, y and radius_m > 0, got {k}")
        reach = k.radius_m + trunc
        lo = np.floor((np.array([k.x - reach, k.y - reach]) - origin[:2]) / res).astype(int)
        hi = np.ceil((np.array([k.x + reach, k.y + reach]) - origin[:2]) / res).astype(int) + 1
        lo = np.clip(lo, 0, shape[:2])
        hi = np.clip(hi, 0, shape[:2])
        if np.any(hi <= lo):
            continue  # the pillar lies outside this map
        xs = origin[0] + res * np.arange(lo[0], hi[0])
        ys = origin[1] + res * np.arange(lo[1], hi[1])
        zs = origin[2] + res * np.arange(shape[2])
        rho = np.hypot(xs[:, None] - k.x, ys[None, :] - k.y)[:, :, None]
        d = np.maximum(rho - k.radius_m, zs[None, None, :] - k.z_top_m)
        d = np.clip(d, -trunc, trunc).astype(out.sdf.dtype)
        block = out.sdf[lo[0]:hi[0], lo[1]:hi[1], :]
        np.minimum(block, d, out=block)
        sblock = out.state[lo[0]:hi[0], lo[1]:hi[1], :]
        sblock[d < 0] = OCCUPIED_STATE
    meta = dict(getattr(terrain_map, "metadata", {}) or {})
    meta["keep_outs"] = [k.to_dict() for k in keep_outs]
    out.metadata = meta
    return out


@dataclass(frozen=True)
class RecoveryParams:
    """Tuning of the recovery behaviour.

    Attributes:
        enabled: Recovery on (default) or off (every snag ends the trial).
        max_recoveries: Bounded retries per mission; one more snag then ends the trial.
        stop_s: Time to stand still after the event before backing away (s).
        backoff_m: Distance to reverse along the executed track (m). It must leave room to
            turn on the spot clear of the new keep-out: 0.9 * backoff_m + keep_out_ahead_m -
            keep_out_radius_m above the footprint's turning radius plus a wheel (0.84 m);
            at 0.8 m a site-3 rover backed off, could not turn, and every replan failed.
        backoff_speed_mps: Reverse speed (m/s).
        backoff_timeout_s: Backing away fails if it takes longer than this (s).
        keep_out_radius_m: Radius of the keep-out pillar placed at the snag (m).
        keep_out_ahead_m: The pillar's centre lies this far ahead of R's position at the
            event, along its heading (the front axle: the leading wheels snag) (m).
        keep_out_height_m: Pillar top above the rover frame's z after backing off (m).
        lookahead_m: Pursuit look-ahead along the reversed track (m).
    """

    enabled: bool = True
    max_recoveries: int = 4
    stop_s: float = 1.0
    backoff_m: float = 1.2
    backoff_speed_mps: float = 0.08
    backoff_timeout_s: float = 30.0
    keep_out_radius_m: float = 0.50
    keep_out_ahead_m: float = 0.55
    keep_out_height_m: float = 1.0
    lookahead_m: float = 0.30

    def validate(self) -> None:
        if self.max_recoveries < 0:
            raise InvalidInput(f"max_recoveries must be >= 0, got {self.max_recoveries}")
        for name in ("backoff_m", "backoff_speed_mps", "backoff_timeout_s",
                     "keep_out_radius_m", "keep_out_height_m", "lookahead_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidInput(f"RecoveryParams.{name} must be finite and > 0, got {v}")
        if self.stop_s < 0 or self.keep_out_ahead_m < 0:
            raise InvalidInput("RecoveryParams.stop_s and keep_out_ahead_m must be >= 0, got "
                               f"{self.stop_s}, {self.keep_out_ahead_m}")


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
    """Reverse along the executed track (newest point first) for params.backoff_m.

    Built from the executed xy track at the moment of the event; update() returns the
    body twist (vx < 0 reverses along -x_R) and whether backing is finished or failed.
    """

    def __init__(self, track_xy: np.ndarray, start_pose: Pose, t_s: float,
                 params: RecoveryParams, turn_rate_rad_s: float) -> None:
        self.path_xy = reverse_track(track_xy, start_pose, params.backoff_m)
        self.params = params
        self.turn_rate_rad_s = turn_rate_rad_s
        self.start_xy = np.array([start_pose.x, start_pose.y])
        self.t0_s = t_s
        self.displacement_m = 0.0

    def update(self, pose: Pose, t_s: float) -> tuple[float, float, str]:
        """Twist (vx_mps, wz_rad_s) and status "backing" | "done" | "failed"."""
        xy = np.array([pose.x, pose.y])
        # Net displacement from the snag (robust to pose jitter, unlike summed steps).
        self.displacement_m = float(np.linalg.norm(xy - self.start_xy))
        if self.displacement_m >= 0.9 * self.params.backoff_m or \
                np.linalg.norm(xy - self.path_xy[-1]) < 0.1:
            return 0.0, 0.0, "done"
        if t_s - self.t0_s > self.params.backoff_timeout_s:
            return 0.0, 0.0, "failed"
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
