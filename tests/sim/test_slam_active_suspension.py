"""SLAM on the PyBullet rover in active-suspension motion (limbs moving, body height changing).

Regression: the wheel-inertial prior used to ignore the limbs, so the body rising or falling
on its legs was motion the prior claimed (with a 2 mm sigma) did not happen; the estimate's
z lagged the truth by ~3 cm on this drive and drifted off on the rough site 2 mission.
"""

import numpy as np

from server.autonomy.localization import LocalizerHealth, SlamLocalizer
from server.autonomy.rover_io import JointCommand
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.sim.sim_rover import SimRover
from server.sim.site_map import load_or_build_site_map
from server.sim.sites import generate_site

SITE, SIZE_M = 1, 16.0
HEIGHT_AMPLITUDE_M = 0.1
"""Body height swing (contacts moved together in R), period HEIGHT_PERIOD_S."""
HEIGHT_PERIOD_S = 4.0
DRIVE_S = 12.0


def test_slam_tracks_the_body_rising_and_falling_on_its_legs() -> None:
    site = generate_site(SITE, 0, SIZE_M)
    global_map = load_or_build_site_map(SITE, seed=0, size_m=SIZE_M)
    errors, health = [], []
    with SimRover(site, SPEC, start=(5.0, 8.0, 0.0), seed=0) as rover:
        loc = SlamLocalizer(SPEC, global_map, rover.truth().world_from_rover, seed=0)
        table = rover.table
        wheel = 0.15 / SPEC.wheel_radius_m
        t = 0.0
        while t < DRIVE_S:
            frame = rover.read()
            state = loc.update(frame)
            truth = rover.truth().world_from_rover.matrix()
            if frame.lidar is not None and t > 2.0:
                errors.append(state.world_from_rover.matrix()[:3, 3] - truth[:3, 3])
                health.append(state.health)
            phase = 2.0 * np.pi * t / HEIGHT_PERIOD_S
            z = np.full(4, SPEC.contact_z_nominal_m + HEIGHT_AMPLITUDE_M * np.sin(phase))
            vz = np.full(4, HEIGHT_AMPLITUDE_M * 2.0 * np.pi / HEIGHT_PERIOD_S * np.cos(phase))
            rover.command(JointCommand(limb_positions_rad=table.angles(z),
                                       limb_velocities_rad_s=table.joint_rates(z, vz),
                                       steer_angles_rad=np.full(4, 0.25 * np.sin(0.2 * np.pi * t)),
                                       wheel_speeds_rad_s=np.full(4, wheel)))
            rover.step(0.05)
            t += 0.05
        moved = np.linalg.norm(truth[:2, 3] - np.array([5.0, 8.0]))
        z_swing = HEIGHT_AMPLITUDE_M
    err = np.asarray(errors)
    print(f"active drive {moved:.2f} m: max |err z| {np.abs(err[:, 2]).max():.3f} m, "
          f"max |err| {np.linalg.norm(err, axis=1).max():.3f} m over {len(err)} sweeps")
    assert moved > 1.2
    assert len(err) > 90
    assert all(h == LocalizerHealth.OK for h in health)
    # The body moved 2 * z_swing up and down; the estimate follows within ~1 cm (was ~3).
    assert np.abs(err[:, 2]).max() < 0.2 * z_swing
    assert np.linalg.norm(err, axis=1).max() < 0.05
