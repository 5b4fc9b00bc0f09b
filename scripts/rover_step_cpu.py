"""Where the SimRover's loop-thread CPU goes per simulated second (thread CPU, not wall).

    PYTHONPATH=. python scripts/rover_step_cpu.py [--site 1] [--no-lidar] [--seconds 10]

Drives the rover straight (wheels at 1 rad/s) with ``step(0.05)`` + ``read()`` + ``truth()``
as the mission does, then times each part alone for the same simulated time: PyBullet's
``stepSimulation``, the joint-state read, the thermal model, the IMU, ``read()`` and
``truth()``. ``time.thread_time`` counts this thread only (the LiDAR worker casts on its
own thread: the process CPU shows it). Backs docs/benchmarks.md (issue 20, item 2).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet as p

from server.autonomy.rover_io import JointCommand
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.sim.sim_rover import PHYSICS_HZ, SimRover
from server.sim.sites import generate_site


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--no-lidar", action="store_true")
    args = ap.parse_args()
    rover = SimRover(generate_site(args.site, 0, 40.0), DEFAULT_SPEC, seed=0,
                     lidar=not args.no_lidar)
    rover.command(JointCommand(limb_positions_rad=rover.table.nominal_angles(DEFAULT_SPEC),
                               steer_angles_rad=np.zeros(4), wheel_speeds_rad_s=np.ones(4)))
    sec = args.seconds
    ticks, steps, imus = int(round(sec / 0.05)), int(round(sec * PHYSICS_HZ)), int(round(sec * 100))
    tt = time.thread_time

    def per_s(c0: float) -> str:
        return f"{1000 * (tt() - c0) / sec:6.1f} ms per sim s"

    c0, p0 = tt(), time.process_time()
    for _ in range(ticks):
        rover.step(0.05)
        rover.read()
        rover.truth()
    print(f"step+read+truth (mission order): thread {per_s(c0)}, "
          f"process {1000 * (time.process_time() - p0) / sec:6.1f} ms per sim s")
    c0 = tt()
    for _ in range(steps):
        p.stepSimulation(physicsClientId=rover.client)
    print("stepSimulation alone:           ", per_s(c0))
    c0 = tt()
    for _ in range(steps):
        states = p.getJointStates(rover.body, rover._flat_idx, physicsClientId=rover.client)
        torques = np.array([st[3] for st in states]).reshape(4, 5)
    print("joint states + array:           ", per_s(c0))
    c0 = tt()
    for _ in range(steps):
        rover.motors.heat(rover.motors.currents_a(torques), rover.dt_phys)
    print("thermal model:                  ", per_s(c0))
    c0 = tt()
    for _ in range(imus):
        rover._sample_imu()
    print("IMU:                            ", per_s(c0))
    c0 = tt()
    for _ in range(ticks):
        rover.read()
    print("read():                         ", per_s(c0))
    c0 = tt()
    for _ in range(ticks):
        rover._truth_at = None
        rover.truth()
    print("truth():                        ", per_s(c0))
    rover.close()


if __name__ == "__main__":
    main()
