"""Drive the simulated rover open-loop with a constant twist and measure it.

Used by ``rover sim drive``, ``rover bench sim`` and the simulator tests: the mobility
controller (passive or active) runs at ``CONTROL_HZ`` on the sensor frames, the failure
monitor watches, eq. (2) energy accumulates; ground truth is used for the metrics only.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from server.autonomy.energy import EnergyMeter
from server.autonomy.errors import InvalidInput
from server.autonomy.failure_monitor import FailureMonitor
from server.autonomy.mobility import ControllerConfig, MobilityController
from server.autonomy.path import Mode
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.sim.sim_rover import SimFaults, SimRover
from server.sim.site import Site

HEADING_GAIN = 0.3
"""Yaw-rate correction per radian of integrated heading error (1/s)."""
HEADING_MAX_RAD_S = 0.05
"""Largest heading-hold yaw-rate correction (rad/s)."""
CONTROL_HZ = 20.0
"""Controller rate (Hz), as the navigator runs it (0.05 s, 12 physics steps per tick)."""


@dataclass
class DriveResult:
    """What one constant-twist drive did (truth-based metrics, monitor events).

    Attributes:
        distance_m: Path length of R's origin in the xy-plane (m).
        displacement_m: (dx, dy) net displacement in G (m).
        energy_kj_per_m: Eq. (2) joint energy per metre (kJ/m); NaN if nothing was driven.
        energy_kj: Eq. (2) joint energy (kJ); hotel_kj apart.
        peak_roll_deg, peak_pitch_deg: Largest |roll|, |pitch| while driving (deg).
        min_wheels_in_contact: Fewest wheels touching the terrain at any sample.
        wheel_lift_s: Time with fewer than four wheels in contact (s).
        failures: Monitor events as dicts (kind, t_s, x, y, detail).
        collapses: Fragile patches broken (truth).
        sim_s, wall_s: Simulated time driven and total wall time incl. set-up (s).
        rtf: Real-time factor of the drive loop: sim_s / loop wall time (set-up excluded).
        cpu_rtf: sim_s / process CPU time of the loop (less sensitive to other jobs).
        setup_s: Wall time to build the world (terrain bodies, LiDAR BVH) and settle (s).
        final_pose: x, y, z, qw, qx, qy, qz of R in G at the end.
        peak_hub_contact: Whether a fork or hub touched the terrain at any tick (truth).
        final_contacts_z: Wheel contact heights in G at the end, limbs 1..4 (m, truth).
    """

    distance_m: float
    displacement_m: tuple[float, float]
    energy_kj_per_m: float
    energy_kj: float
    hotel_kj: float
    peak_roll_deg: float
    peak_pitch_deg: float
    min_wheels_in_contact: int
    wheel_lift_s: float
    failures: list[dict[str, object]]
    collapses: int
    sim_s: float
    wall_s: float
    rtf: float
    cpu_rtf: float = float("nan")
    setup_s: float = 0.0
    final_pose: dict[str, float] = field(default_factory=dict)
    peak_hub_contact: bool = False
    final_contacts_z: list[float] = field(default_factory=list)

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def run_drive(site: Site, mode: Mode | str, seconds: float, vx_mps: float, wz_rad_s: float = 0.0,
              start: tuple[float, float, float] | None = None, seed: int = 0, lidar: bool = False,
              spec: RoverSpec = DEFAULT_SPEC, config: ControllerConfig | None = None,
              faults: SimFaults | None = None, stop_on_failure: bool = False,
              trace: list[dict[str, float]] | None = None, hold_heading: bool = True) -> DriveResult:
    """Drive ``seconds`` of sim time at a constant twist and report.

    Args:
        site: Terrain.
        mode: Mobility mode (passive: limbs locked; active: eq. (1) suspension).
        seconds: Sim time to drive (s), > 0.
        vx_mps, wz_rad_s: Body twist.
        start: (x, y, yaw) in G; None: the site's suggested start.
        seed: Simulator seed.
        lidar: Simulate the LiDAR at 10 Hz (as a mission would).
        stop_on_failure: End at the first monitor event.
        trace: If given, one dict per control tick is appended (t, x, y, z, roll, pitch).
        hold_heading: Correct yaw drift with the integrated gyro rate.
    """
    if not (math.isfinite(seconds) and seconds > 0.0):
        raise InvalidInput(f"drive time must be > 0 s, got {seconds}")
    if abs(vx_mps) > spec.drive_speed_max_mps:
        raise InvalidInput(f"|vx| {vx_mps} m/s exceeds the rover's {spec.drive_speed_max_mps} m/s")
    mode = Mode(mode)
    wall0 = time.perf_counter()
    rover = SimRover(site, spec=spec, start=start, seed=seed, lidar=lidar, faults=faults)
    try:
        ctrl = MobilityController(spec, config)
        monitor = FailureMonitor(spec)
        meter = EnergyMeter(spec)
        dt = 1.0 / CONTROL_HZ
        t_end = rover.t_s + seconds
        tr = rover.truth()
        last_xy = tr.world_from_rover.position[:2].copy()
        start_xy = last_xy.copy()
        distance = peak_roll = peak_pitch = lift_s = 0.0
        min_contact = 4
        hub = False
        events: list[dict[str, object]] = []
        sim0 = rover.t_s
        setup_s = time.perf_counter() - wall0
        loop_wall0, loop_cpu0 = time.perf_counter(), time.process_time()
        heading_err = 0.0
        while rover.t_s < t_end - 1e-9:
            frame = rover.read()
            # Heading hold from the integrated gyro (no truth): yaw drifts open-loop when one
            # wheel at a time climbs.
            heading_err += (float(frame.gyro_rad_s[2]) - wz_rad_s) * dt
            wz_cmd = wz_rad_s - float(np.clip(HEADING_GAIN * heading_err, -HEADING_MAX_RAD_S,
                                                HEADING_MAX_RAD_S)) if hold_heading else wz_rad_s
            meter.add(frame, dt)
            tr = rover.truth()
            pose = tr.world_from_rover
            for ev in monitor.update(frame, pose, commanded_vx_mps=vx_mps, commanded_wz_rad_s=wz_rad_s,
                                     mode=mode):
                events.append(ev.to_dict())
            if stop_on_failure and events:
                break
            cmd = ctrl.update(frame, vx_mps, wz_cmd, mode, dt=dt)
            rover.command(cmd)
            rover.step(dt)
            xy = pose.position[:2]
            distance += float(np.linalg.norm(xy - last_xy))
            last_xy = xy.copy()
            roll, pitch, _ = pose.rpy()
            peak_roll = max(peak_roll, abs(roll))
            peak_pitch = max(peak_pitch, abs(pitch))
            n_contact = int(tr.in_contact.sum())
            min_contact = min(min_contact, n_contact)
            if n_contact < 4:
                lift_s += dt
            if trace is not None:
                trace.append({"t": frame.t_s, "x": float(xy[0]), "y": float(xy[1]), "z": pose.z,
                              "roll": roll, "pitch": pitch, "contacts": n_contact})
            hub = hub or bool(rover.hub_contacts().any())
        final_truth = rover.truth()
        final = final_truth.world_from_rover
        sim_s = rover.t_s - sim0
        loop_wall = time.perf_counter() - loop_wall0
        loop_cpu = time.process_time() - loop_cpu0
        wall = time.perf_counter() - wall0
        return DriveResult(
            distance_m=distance,
            displacement_m=(float(final.x - start_xy[0]), float(final.y - start_xy[1])),
            energy_kj_per_m=meter.kj_per_m(distance),
            energy_kj=meter.total_j / 1000.0,
            hotel_kj=meter.hotel_j / 1000.0,
            peak_roll_deg=math.degrees(peak_roll),
            peak_pitch_deg=math.degrees(peak_pitch),
            min_wheels_in_contact=min_contact,
            wheel_lift_s=lift_s,
            failures=events,
            collapses=len(rover.collapses),
            sim_s=sim_s,
            wall_s=wall,
            rtf=sim_s / loop_wall if loop_wall > 0 else float("inf"),
            cpu_rtf=sim_s / loop_cpu if loop_cpu > 0 else float("inf"),
            setup_s=setup_s,
            final_pose=final.to_dict(),
            peak_hub_contact=hub,
            final_contacts_z=[float(z) for z in final_truth.contacts_world[:, 2]],
        )
    finally:
        rover.close()
