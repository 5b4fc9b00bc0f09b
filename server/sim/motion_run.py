"""One short planner motion driven in PyBullet from a settled start, with what went wrong.

Used by the conservatism report (``server.campaign.conservatism``): the rover is set down at
the start (level, or tilted as the planner settles it) and a straight motion of 0.5-1.5 m is
driven the way the path tracker drives a straight segment (heading to the end
point on the TRUE pose, the mobility controller in the given mode, the failure monitor
watching) on a crop of the site around the motion, so each run is independent of the others
(a collapsed crust patch stays broken only in its own run) and cheap to set up.

Frames: G world (z up), R rover; metres, seconds, radians.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.failure_monitor import FailureMonitor
from server.autonomy.mobility import MobilityController
from server.autonomy.path import Mode
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import wrap_angle
from server.sim.raycast import MeshRaycaster
from server.sim.sim_rover import SimRover
from server.sim.site import Site

CONTROL_DT_S = 0.05
"""Control period (s), as the navigator runs it."""
CROP_MARGIN_M = 2.0
"""Terrain kept around the motion's start and end (m): the footprint's half-diagonal
(0.71 m) plus a wheel, with room to spare for a drift sideways."""
TIME_FACTOR = 2.0
"""Sim-time limit of a run: this many times the motion's length at the nominal speed..."""
EXTRA_S = 5.0
"""...plus this (s), longer than the monitor's 3 s stall window."""
REACHED_M = 0.03
"""The motion is done once R's origin is this close (m) to the end along the motion."""
YAW_GAIN = 1.0
"""Yaw rate per radian of heading error to the end point (1/s)."""
TRACE_EVERY = 10
"""Keep one trace point every this many control ticks (0.5 s)."""


@dataclass
class MotionRun:
    """What one driven motion did (simulator truth and the failure monitor's events).

    Attributes:
        length_m: The motion's planned length (m).
        progress_m: Furthest progress of R's origin along the motion (m).
        reached: Progress came within ``REACHED_M`` of the end inside the time limit.
        lateral_m: Largest distance of R's origin from the motion's line (m).
        sim_s: Sim time driven (s), the start's settling excluded.
        peak_tilt_deg: Largest roll or pitch magnitude (deg).
        hub_contact_s: Time with a fork or hub touching the terrain (s).
        hub_contact_at_start: A fork or hub touched the terrain at the settled start.
        max_wheel_lift_m: Largest gap (m) between a wheel out of contact and the terrain
            straight below it (0 when all wheels always touched).
        wheel_lift_s: Time with fewer than four wheels in contact (s).
        monitor_kinds: Kinds of the monitor's events, in order (``FailureKind`` values).
        collapses: Fragile patches broken.
        start_tilt_deg: Roll/pitch magnitude at the settled start (deg).
        trace: (x, y) of R every ``TRACE_EVERY`` ticks ("path"), and (x, y) of R at the ticks a
            fork or hub touched the terrain ("hub", the first 50).
    """

    length_m: float
    progress_m: float
    reached: bool
    lateral_m: float
    sim_s: float
    peak_tilt_deg: float
    hub_contact_s: float
    hub_contact_at_start: bool
    max_wheel_lift_m: float
    wheel_lift_s: float
    monitor_kinds: list[str]
    collapses: int
    start_tilt_deg: float
    trace: dict[str, list[list[float]]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def crop_site(site: Site, xy_min: tuple[float, float], xy_max: tuple[float, float]) -> Site:
    """The part of ``site`` whose triangles have their centroid in the box [xy_min, xy_max]
    (G, m), in the same coordinates, with the fragile patches that keep a triangle.

    Raises:
        InvalidInput: The box is empty or holds no triangle.
    """
    lo, hi = np.asarray(xy_min, dtype=float), np.asarray(xy_max, dtype=float)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise InvalidInput(f"crop box must have xy_min < xy_max, got {xy_min} and {xy_max}")
    tris = np.asarray(site.triangles)
    cent = site.vertices[tris].mean(axis=1)[:, :2]
    keep = np.all((cent >= lo) & (cent <= hi), axis=1)
    if not keep.any():
        raise InvalidInput(f"the crop box {xy_min}-{xy_max} holds no terrain of site {site.site_id}")
    used, inverse = np.unique(tris[keep].reshape(-1), return_inverse=True)
    kept_cent = cent[keep]
    fragile = tuple(fp for fp in site.fragile
                    if np.any(np.hypot(kept_cent[:, 0] - fp.x, kept_cent[:, 1] - fp.y) <= fp.radius_m))
    return Site(site_id=site.site_id, seed=site.seed, size_m=site.size_m, vertices=site.vertices[used],
                triangles=inverse.reshape(-1, 3).astype(np.int32), fragile=fragile, mission=None,
                stats={"cropped_from": site.stats.get("mesh_sha256", ""), "crop_min": lo.tolist(),
                       "crop_max": hi.tolist()},
                resolution_m=site.resolution_m)


def run_motion(site: Site, spec: RoverSpec, start_xy: tuple[float, float], end_xy: tuple[float, float],
               mode: Mode | str, seed: int, crop: bool = True,
               start_tilt_rad: tuple[float, float] | None = None) -> MotionRun:
    """Settle the rover at ``start_xy`` facing ``end_xy`` and drive the straight motion.

    Args:
        site: The whole site (cropped here around the motion unless ``crop`` is False).
        spec: Rover numbers.
        start_xy, end_xy: The motion's ends in G (m); 0.05 m apart at least.
        mode: Mobility mode of the whole drive (passive: locked limbs; active: eq. (1)).
        seed: Simulator seed (IMU noise).
        crop: Drive on a crop of ``CROP_MARGIN_M`` around the motion (much faster set-up).
        start_tilt_rad: (roll, pitch) to set the rover down with (the planner's settled
            stance); None: level (``SimRover.settle_start``).

    Raises:
        InvalidInput: Ends not finite, too close together, or off the site.
    """
    p0, p1 = np.asarray(start_xy, dtype=float), np.asarray(end_xy, dtype=float)
    if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(p1))):
        raise InvalidInput(f"motion ends must be finite, got {start_xy} -> {end_xy}")
    length = float(np.linalg.norm(p1 - p0))
    if length < 0.05:
        raise InvalidInput(f"motion {start_xy} -> {end_xy} is {length:.3f} m long; give at least 0.05 m")
    mode = Mode(mode)
    if crop:
        site = crop_site(site, tuple(np.minimum(p0, p1) - CROP_MARGIN_M),  # type: ignore[arg-type]
                         tuple(np.maximum(p0, p1) + CROP_MARGIN_M))  # type: ignore[arg-type]
    u = (p1 - p0) / length
    heading = math.atan2(u[1], u[0])
    v = spec.drive_speed_nominal_mps
    limit_s = TIME_FACTOR * length / v + EXTRA_S
    caster = MeshRaycaster(site.vertices, site.triangles)
    down = np.tile([0.0, 0.0, -1.0], (4, 1))
    r = spec.wheel_radius_m
    with SimRover(site, spec, start=(float(p0[0]), float(p0[1]), heading), seed=seed, lidar=False,
                  start_tilt_rad=start_tilt_rad) as rover:
        ctrl = MobilityController(spec)
        monitor = FailureMonitor(spec)
        t0 = rover.t_s
        tr = rover.truth()
        roll, pitch, _ = tr.world_from_rover.rpy()
        start_tilt = math.degrees(max(abs(roll), abs(pitch)))
        hub_start = bool(rover.hub_contacts().any())
        progress = lateral = peak_tilt = hub_s = lift_s = max_lift = 0.0
        kinds: list[str] = []
        path: list[list[float]] = []
        hubs: list[list[float]] = []
        tick = 0
        reached = False
        while rover.t_s - t0 < limit_s:
            frame = rover.read()
            tr = rover.truth()
            pose = tr.world_from_rover
            rel = np.array([pose.x, pose.y]) - p0
            along = float(rel @ u)
            progress = max(progress, along)
            lateral = max(lateral, abs(float(rel[0] * u[1] - rel[1] * u[0])))
            roll, pitch, yaw = pose.rpy()
            peak_tilt = max(peak_tilt, math.degrees(max(abs(roll), abs(pitch))))
            hub = rover.hub_contacts()
            if hub.any():
                hub_s += CONTROL_DT_S
                hubs.append([round(pose.x, 3), round(pose.y, 3)])
            lifted = ~tr.in_contact
            if lifted.any():
                lift_s += CONTROL_DT_S
                centres = tr.contacts_world[lifted] + np.array([0.0, 0.0, r])
                rng, _ = caster.cast(centres, down[: int(lifted.sum())])
                gaps = np.where(np.isfinite(rng), rng - r, 0.0)
                max_lift = max(max_lift, float(np.max(gaps)))
            if tick % TRACE_EVERY == 0:
                path.append([round(pose.x, 3), round(pose.y, 3)])
            tick += 1
            if along >= length - REACHED_M:
                reached = True
                break
            vx = v if along < length else 0.0
            for ev in monitor.update(frame, pose, commanded_vx_mps=vx, commanded_wz_rad_s=0.0, mode=mode):
                kinds.append(ev.kind.value)
            # Steer at the point one lookahead beyond the projection (the end, at most).
            target = p0 + u * min(length, max(along, 0.0) + 0.6)
            err = float(wrap_angle(math.atan2(target[1] - pose.y, target[0] - pose.x) - yaw))
            wz = float(np.clip(YAW_GAIN * err, -v / 0.5, v / 0.5))
            rover.command(ctrl.update(frame, v * max(0.0, math.cos(err)), wz, mode, dt=CONTROL_DT_S))
            rover.step(CONTROL_DT_S)
        path.append([round(pose.x, 3), round(pose.y, 3)])
        return MotionRun(
            length_m=length, progress_m=progress, reached=reached, lateral_m=lateral,
            sim_s=rover.t_s - t0, peak_tilt_deg=peak_tilt, hub_contact_s=hub_s,
            hub_contact_at_start=hub_start, max_wheel_lift_m=max_lift, wheel_lift_s=lift_s,
            monitor_kinds=kinds, collapses=len(rover.collapses), start_tilt_deg=start_tilt,
            trace={"path": path, "hub": hubs[:50]},
        )
