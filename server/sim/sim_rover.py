"""The PyBullet rover: wheel-on-limb dynamics on a site mesh, implementing RoverIO.

Physics at 240 Hz in a private DIRECT client (headless, no wall clock), deterministic for a
given seed and command sequence. Sensors: joint encoders, applied joint torques (read in
position/velocity control, where pybullet reports them), motor currents and winding
temperatures (server/sim/sensors.py), a 6-axis force/torque sensor at each steering joint,
a 100 Hz IMU, and the LiDAR (server/sim/lidar.py) at its 10 Hz rate. Ground truth
(``truth()``) is for metrics only.

LiDAR timing: sweeps are taken every 0.1 s from one physics step after the rover comes to
rest, i.e. at the first physics step of every other 20 Hz control tick. A sweep is cast on
the LiDAR's worker thread while the rest of that ``step`` call runs the physics, and the
next ``read`` hands it out with its own ``t_s`` (the instant of the sweep, up to one tick
before the frame's ``t_s``: the sensor's latency). The result does not depend on thread
timing.

Actuators: limbs and steering are position servos; wheels are velocity servos while any
wheel is commanded to turn, and are braked at their angles (position hold) while all are
commanded to stand still, so a locked-limb stance does not creep and wind up.

Frames: world G (z up), rover R (base link, chassis centre). Units SI.
"""

from __future__ import annotations

import math
import tempfile
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from server.autonomy.errors import InvalidInput
from server.autonomy.limb_kinematics import LimbLookupTable
from server.autonomy.rover_io import GroundTruth, JointCommand, LidarScan, SensorFrame
from server.autonomy.rover_spec import DEFAULT_SPEC, RoverSpec
from server.autonomy.transforms import Pose
from server.sim.lidar import LidarModel
from server.sim.raycast import MeshRaycaster
from server.sim.sensors import ImuModel, MotorModel
from server.sim.site import Site
from server.sim.terrain_body import CollapseEvent, TerrainBody
from server.sim.urdf import joint_name, write_rover_urdf

PHYSICS_HZ = 240.0
SOLVER_ITERATIONS = 30
LIMB_POSITION_GAIN = 0.3
STEER_POSITION_GAIN = 0.3
VELOCITY_GAIN = 1.0
WHEEL_BRAKE_POSITION_GAIN = 0.3
"""Position gain of the wheel brake: wheels commanded to stand still hold their angle."""
FREE_WHEEL_TORQUE_NM = 0.5
"""Drive friction while the wheels roll freely during ``settle_start`` (N m)."""
BREAK_CHECK_STEPS = 4
"""Fragile lids are checked for breaking every this many physics steps (60 Hz)."""
SETTLE_S = 1.5
"""Time given to ``settle_start`` to come to rest (s)."""
CONTACT_PROCESSING_THRESHOLD_M = 0.0
"""Rover contact points with a separation above this (m) are not handed to the solver.
Bullet's default (unbounded) also solves the speculative points within its 2 cm breaking
threshold; 0 keeps only touching points: ~25 % less time per step on site 2 with the same
motion on the tests' drives (measured). (Pyramid instead of cone friction would save ~15 %
more but lets the wheels out-run their no-slip distance by 3 %, so it stays off.)"""


@dataclass(frozen=True)
class SimFaults:
    """Injected hardware faults.

    Attributes:
        heat_scale: Multiplier on every winding's thermal resistance (> 1 overheats sooner).
        hot_joint: (limb index 0..3, joint index 0..4) receiving ``hot_joint_scale`` as well.
        hot_joint_scale: Extra thermal multiplier for ``hot_joint``.
        wheel_torque_scale: Multiplier on the drive motors' torque limit (< 1: weak drives).
    """

    heat_scale: float = 1.0
    hot_joint: tuple[int, int] | None = None
    hot_joint_scale: float = 1.0
    wheel_torque_scale: float = 1.0

    def heat_array(self) -> np.ndarray:
        h = np.full((4, 5), self.heat_scale)
        if self.hot_joint is not None:
            h[self.hot_joint] *= self.hot_joint_scale
        return h


def _rot(q_xyzw: tuple[float, ...]) -> np.ndarray:
    """3x3 rotation of a pybullet (x, y, z, w) quaternion."""
    return np.asarray(p.getMatrixFromQuaternion(q_xyzw), dtype=float).reshape(3, 3)


class SimRover:
    """A simulated rover on a site.

    Args:
        site: Terrain (mesh in G, fragile patches).
        spec: Rover numbers.
        start: (x, y, yaw) start in G (m, rad); None uses the site's suggested start, else
            the site centre.
        seed: Seed of every random choice (IMU bias and noise, LiDAR noise).
        lidar: Simulate the LiDAR at its rate (costs time).
        faults: Injected faults, or None.
        settle: Place the rover at rest on the terrain at construction (``settle_start``).
        start_tilt_rad: (roll, pitch) of R in G (rad) to set the rover down with, e.g. the
            planner's settled stance; None sets it down level.
    """

    def __init__(self, site: Site, spec: RoverSpec = DEFAULT_SPEC,
                 start: tuple[float, float, float] | None = None, seed: int = 0,
                 lidar: bool = True, faults: SimFaults | None = None, settle: bool = True,
                 start_tilt_rad: tuple[float, float] | None = None) -> None:
        if start is None:
            start = site.mission.start if site.mission is not None else (site.size_m / 2, site.size_m / 2, 0.0)
        if not all(math.isfinite(v) for v in start):
            raise InvalidInput(f"start must be finite (x, y, yaw), got {start}")
        if not (0.0 <= start[0] <= site.size_m and 0.0 <= start[1] <= site.size_m):
            raise InvalidInput(f"start ({start[0]}, {start[1]}) lies outside the site [0, {site.size_m}] m")
        self.site = site
        self.spec = spec
        self.start = (float(start[0]), float(start[1]), float(start[2]))
        if start_tilt_rad is not None and not all(math.isfinite(v) and abs(v) < math.pi / 2 for v in start_tilt_rad):
            raise InvalidInput(f"start tilt must be finite (roll, pitch) under 90 deg, got {start_tilt_rad}")
        self.start_tilt = None if start_tilt_rad is None else (float(start_tilt_rad[0]), float(start_tilt_rad[1]))
        self.faults = faults or SimFaults()
        self.rng = np.random.default_rng(seed)
        self.dt_phys = 1.0 / PHYSICS_HZ
        self.t_s = 0.0
        self._steps = 0
        self._truth_at: tuple[int, GroundTruth] | None = None  # truth() of the current step
        self.client = int(p.connect(p.DIRECT))
        c = self.client
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt_phys, numSolverIterations=SOLVER_ITERATIONS,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)
        self.terrain = TerrainBody(c, site, spec.wheel_friction)
        with tempfile.TemporaryDirectory(prefix="europa_urdf_") as tmp:
            urdf = write_rover_urdf(spec, Path(tmp))
            self.body = int(p.loadURDF(str(urdf), [start[0], start[1], 5.0],
                                       flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c))
        names = {p.getJointInfo(self.body, j, physicsClientId=c)[1].decode(): j
                 for j in range(p.getNumJoints(self.body, physicsClientId=c))}
        self.joint_idx = np.array([[names[joint_name(i, j)] for j in range(5)] for i in range(4)])
        self._flat_idx = self.joint_idx.reshape(-1).tolist()
        self._brake_rad: list[float] | None = None
        for i in range(4):
            p.changeDynamics(self.body, int(self.joint_idx[i, 3]), lateralFriction=spec.wheel_friction,
                             physicsClientId=c)
            p.changeDynamics(self.body, int(self.joint_idx[i, 4]), lateralFriction=spec.wheel_friction,
                             contactStiffness=spec.tire_stiffness_n_m, contactDamping=spec.tire_damping_n_s_m,
                             physicsClientId=c)
            p.enableJointForceTorqueSensor(self.body, int(self.joint_idx[i, 3]), True, physicsClientId=c)
        p.changeDynamics(self.body, -1, lateralFriction=0.6, physicsClientId=c)
        for link in range(-1, p.getNumJoints(self.body, physicsClientId=c)):
            p.changeDynamics(self.body, link, contactProcessingThreshold=CONTACT_PROCESSING_THRESHOLD_M,
                             physicsClientId=c)
        self.table = LimbLookupTable.build(spec)
        self.imu = ImuModel(spec, self.rng)
        self.motors = MotorModel(spec, self.faults.heat_array())
        self._torques = np.zeros((4, 5))
        self._gyro = np.zeros(3)
        self._accel = np.array([0.0, 0.0, 9.81])
        self._imu_period = 1.0 / spec.imu.rate_hz
        self._next_imu_t = 0.0
        self._imu_last_v = np.zeros(3)
        self._imu_last_t = 0.0
        self._lidar = None
        self._lidar_period = 1.0 / spec.lidar.rate_hz
        self._next_lidar_t = 0.0
        self._pending_scan: LidarScan | None = None
        self._scan_future: Future[LidarScan] | None = None
        self._settling = False
        # One BVH of the site mesh, shared by the start placement and the LiDAR.
        self._caster = MeshRaycaster(site.vertices, site.triangles)
        if lidar:
            self._lidar = LidarModel(spec, site.vertices, site.triangles, seed, raycaster=self._caster)
        self._hold_limbs = self.table.nominal_angles(spec)
        self._cmd = JointCommand(limb_positions_rad=self._hold_limbs.copy())
        self.command(self._cmd)
        if settle:
            self.settle_start()

    # ----------------------------------------------------------------------------- placing
    def settle_start(self, duration_s: float = SETTLE_S) -> None:
        """Put the rover, level (or at ``start_tilt``), limbs nominal, just above the terrain at
        ``start`` and let it come to rest (limbs held, wheels braked) for ``duration_s`` of sim
        time. Tilted, the chassis is raised until no wheel's nominal contact is below the ground
        under it."""
        x, y, yaw = self.start
        rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        contacts = (rot @ self.spec.footprint_array.T).T + np.array([x, y])
        origins = np.column_stack([contacts, np.full(4, 1e3)])
        rng_m, _ = self._caster.cast(origins, np.tile([0.0, 0.0, -1.0], (4, 1)))
        if not np.all(np.isfinite(rng_m)):
            raise InvalidInput(f"no terrain under the start ({x:.2f}, {y:.2f}); pick a start on the site")
        roll, pitch = self.start_tilt or (0.0, 0.0)
        quat = p.getQuaternionFromEuler([roll, pitch, yaw])
        # Height of each nominal wheel contact below R's origin, at this attitude (level: the
        # nominal contact height for all four).
        fp = self.spec.footprint_array
        nominal = np.column_stack([fp, np.full(4, self.spec.contact_z_nominal_m)])
        drop = (_rot(quat) @ nominal.T).T[:, 2]
        z0 = float(np.max((1e3 - rng_m) - drop)) + 0.02
        p.resetBasePositionAndOrientation(self.body, [x, y, z0], quat, physicsClientId=self.client)
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        self._hold_limbs = self.table.nominal_angles(self.spec)
        for i in range(4):
            for j in range(5):
                q = self._hold_limbs[i, j] if j < 3 else 0.0
                p.resetJointState(self.body, int(self.joint_idx[i, j]), q, 0.0, physicsClientId=self.client)
        # Free-rolling wheels first, so the drop does not lock stress into the wheel contacts.
        # No LiDAR sweeps while settling; the first comes at the first step after it.
        self._settling = True
        self._truth_at = None
        self.command(JointCommand(limb_positions_rad=self._hold_limbs.copy()))
        self._wheel_force_nm(FREE_WHEEL_TORQUE_NM)
        self.step(duration_s / 2.0)
        self.command(JointCommand(limb_positions_rad=self._hold_limbs.copy()))
        self.step(duration_s / 2.0)
        self._settling = False
        self._next_lidar_t = self.t_s + self.dt_phys

    def place(self, x: float, y: float, yaw: float, duration_s: float = SETTLE_S) -> None:
        """Lift the rover and set it down at (x, y) in G (m) heading ``yaw`` (rad), level and
        limbs nominal, and let it settle for ``duration_s`` of sim time (an operator's
        intervention; ``server.mission.intervention``). Raises InvalidInput off the site."""
        if not (all(math.isfinite(v) for v in (x, y, yaw)) and 0.0 <= x <= self.site.size_m
                and 0.0 <= y <= self.site.size_m):
            raise InvalidInput(f"set-down pose ({x}, {y}, {yaw}) must be finite and on the site")
        self.start = (float(x), float(y), float(yaw))
        self.start_tilt = None  # an operator sets the rover down level
        self.settle_start(duration_s)

    # ----------------------------------------------------------------------------- RoverIO
    def command(self, cmd: JointCommand) -> None:
        """Set joint targets; they hold until the next command."""
        c, b, s = self.client, self.body, self.spec
        steer = np.asarray(cmd.steer_angles_rad, float).reshape(4)
        wheel = np.asarray(cmd.wheel_speeds_rad_s, float).reshape(4)
        if not (np.all(np.isfinite(steer)) and np.all(np.isfinite(wheel))):
            raise InvalidInput("JointCommand steer angles and wheel speeds must be finite")
        limb_idx = self.joint_idx[:, :3].reshape(-1).tolist()
        if cmd.limb_positions_rad is not None:
            q = np.asarray(cmd.limb_positions_rad, float).reshape(4, 3)
            v = (np.zeros((4, 3)) if cmd.limb_velocities_rad_s is None
                 else np.asarray(cmd.limb_velocities_rad_s, float).reshape(4, 3))
            self._hold_limbs = q.copy()
            p.setJointMotorControlArray(b, limb_idx, p.POSITION_CONTROL, targetPositions=q.reshape(-1).tolist(),
                                        targetVelocities=v.reshape(-1).tolist(),
                                        forces=[s.limb_torque_limit_nm] * 12,
                                        positionGains=[LIMB_POSITION_GAIN] * 12,
                                        velocityGains=[VELOCITY_GAIN] * 12, physicsClientId=c)
        elif cmd.limb_velocities_rad_s is not None:
            v = np.clip(np.asarray(cmd.limb_velocities_rad_s, float).reshape(4, 3),
                        -s.limb_speed_limit_rad_s, s.limb_speed_limit_rad_s)
            p.setJointMotorControlArray(b, limb_idx, p.VELOCITY_CONTROL, targetVelocities=v.reshape(-1).tolist(),
                                        forces=[s.limb_torque_limit_nm] * 12, physicsClientId=c)
        else:
            p.setJointMotorControlArray(b, limb_idx, p.POSITION_CONTROL,
                                        targetPositions=self._hold_limbs.reshape(-1).tolist(),
                                        forces=[s.limb_torque_limit_nm] * 12,
                                        positionGains=[LIMB_POSITION_GAIN] * 12,
                                        velocityGains=[VELOCITY_GAIN] * 12, physicsClientId=c)
        p.setJointMotorControlArray(b, self.joint_idx[:, 3].tolist(), p.POSITION_CONTROL,
                                    targetPositions=steer.tolist(), forces=[s.steer_torque_limit_nm] * 4,
                                    positionGains=[STEER_POSITION_GAIN] * 4, velocityGains=[VELOCITY_GAIN] * 4,
                                    physicsClientId=c)
        wheel = np.clip(wheel, -s.wheel_speed_limit_rad_s, s.wheel_speed_limit_rad_s)
        wheel_torque = [s.wheel_torque_limit_nm * self.faults.wheel_torque_scale] * 4
        wheels = self.joint_idx[:, 4].tolist()
        if np.any(wheel != 0.0):
            p.setJointMotorControlArray(b, wheels, p.VELOCITY_CONTROL, targetVelocities=wheel.tolist(),
                                        forces=wheel_torque, physicsClientId=c)
            self._brake_rad = None
        elif self._brake_rad is None:
            # Standing: brake the wheels at their angles. A zero-speed velocity motor creeps,
            # and with the limbs locked the wheels creeping against each other wind the
            # limb torques up towards their limits (statically indeterminate stance).
            states = p.getJointStates(b, wheels, physicsClientId=c)
            self._brake_rad = [float(st[0]) for st in states]
            p.setJointMotorControlArray(b, wheels, p.POSITION_CONTROL, targetPositions=self._brake_rad,
                                        targetVelocities=[0.0] * 4, forces=wheel_torque,
                                        positionGains=[WHEEL_BRAKE_POSITION_GAIN] * 4,
                                        velocityGains=[VELOCITY_GAIN] * 4, physicsClientId=c)
        self._cmd = cmd

    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds (rounded to whole 240 Hz steps, >= 1)."""
        if not math.isfinite(dt) or dt < 0.0:
            raise InvalidInput(f"step dt must be a finite time >= 0 s, got {dt}")
        n = max(1, int(round(dt * PHYSICS_HZ)))
        c, body, joints, motors = self.client, self.body, self._flat_idx, self.motors
        step_sim, joint_states = p.stepSimulation, p.getJointStates
        for _ in range(n):
            step_sim(physicsClientId=c)
            self._steps += 1
            self.t_s = self._steps * self.dt_phys
            states = joint_states(body, joints, physicsClientId=c)
            self._torques = np.array([st[3] for st in states]).reshape(4, 5)
            motors.heat(motors.currents_a(self._torques), self.dt_phys)
            if self.t_s + 1e-9 >= self._next_imu_t:
                self._sample_imu()
                self._next_imu_t += self._imu_period
            if self._lidar is not None and not self._settling and self.t_s + 1e-9 >= self._next_lidar_t:
                # The sweep is cast on the LiDAR's worker thread while the physics goes on;
                # read() hands it out (a newer sweep replaces an unread one, as before).
                self._collect_scan()
                self._scan_future = self._lidar.start_scan(self._world_from_rover_matrix(), self.t_s)
                self._next_lidar_t += self._lidar_period
            if self.terrain.patches and self._steps % BREAK_CHECK_STEPS == 0:
                pos, _ = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
                self.terrain.check_breaks(self.body, np.asarray(pos[:2]), self.t_s)

    def read(self) -> SensorFrame:
        """Sensor frame now (no ground truth). The LiDAR sweep, if any, is handed out once."""
        c = self.client
        states = p.getJointStates(self.body, self._flat_idx, physicsClientId=c)
        q = np.array([st[0] for st in states]).reshape(4, 5)
        qd = np.array([st[1] for st in states]).reshape(4, 5)
        tau = self._torques.copy()
        wrench = self._steer_wrenches_rover(np.array([states[i * 5 + 3][2] for i in range(4)], float))
        self._collect_scan()
        scan, self._pending_scan = self._pending_scan, None
        return SensorFrame(
            t_s=self.t_s,
            joint_positions_rad=q,
            joint_velocities_rad_s=qd,
            joint_torques_nm=tau,
            motor_currents_a=self.motors.currents_a(tau),
            winding_temps_c=self.motors.temps_c.copy(),
            wheel_wrenches_rover=wrench,
            gyro_rad_s=self._gyro.copy(),
            accel_m_s2=self._accel.copy(),
            lidar=scan,
        )

    # ----------------------------------------------------------------------------- truth
    def truth(self) -> GroundTruth:
        """Ground-truth pose and wheel contacts (metrics only, never for the autonomy).

        Computed once per physics step: a truth-localized navigator and the mission loop
        both ask for it between the same two steps (the arrays are copies each call).
        """
        if self._truth_at is not None and self._truth_at[0] == self._steps:
            t = self._truth_at[1]
            return GroundTruth(t_s=t.t_s, world_from_rover=t.world_from_rover,
                               contacts_world=t.contacts_world.copy(), in_contact=t.in_contact.copy())
        c = self.client
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        if orn[3] < 0:
            orn = tuple(-v for v in orn)
        pose = Pose(float(pos[0]), float(pos[1]), float(pos[2]), float(orn[3]), float(orn[0]),
                    float(orn[1]), float(orn[2]))
        terrain = set(self.terrain.body_ids)
        contacts = np.zeros((4, 3))
        in_contact = np.zeros(4, dtype=bool)
        # One query for the whole rover, grouped by link (same points, same order as one
        # query per wheel link; 4x fewer passes over the contact manifolds).
        by_link: dict[int, list[tuple[float, float, float]]] = {}
        for cp in p.getContactPoints(bodyA=self.body, physicsClientId=c):
            if cp[2] in terrain:
                by_link.setdefault(cp[3], []).append(cp[6])
        for i in range(4):
            wheel_link = int(self.joint_idx[i, 4])
            pts = by_link.get(wheel_link)
            if pts:
                contacts[i] = np.mean(np.asarray(pts, float), axis=0)
                in_contact[i] = True
            else:
                centre = np.asarray(p.getLinkState(self.body, wheel_link, physicsClientId=c)[4], float)
                contacts[i] = centre - np.array([0.0, 0.0, self.spec.wheel_radius_m])
        self._truth_at = (self._steps, GroundTruth(t_s=self.t_s, world_from_rover=pose,
                                                   contacts_world=contacts.copy(),
                                                   in_contact=in_contact.copy()))
        return GroundTruth(t_s=self.t_s, world_from_rover=pose, contacts_world=contacts,
                           in_contact=in_contact)

    def hub_contacts(self) -> np.ndarray:
        """(4,) whether each fork/hub touches the terrain (truth, for tests and metrics)."""
        terrain = set(self.terrain.body_ids)
        out = np.zeros(4, dtype=bool)
        for i in range(4):
            cps = p.getContactPoints(bodyA=self.body, linkIndexA=int(self.joint_idx[i, 3]),
                                     physicsClientId=self.client)
            out[i] = any(cp[2] in terrain for cp in cps)
        return out

    @property
    def collapses(self) -> list[CollapseEvent]:
        """Fragile patches broken so far (truth)."""
        return list(self.terrain.collapses)

    def close(self) -> None:
        """Stop the LiDAR worker and disconnect the physics client (idempotent)."""
        if self._lidar is not None:
            self._collect_scan()
            self._lidar.close()
        if self.client >= 0:
            p.disconnect(physicsClientId=self.client)
            self.client = -1

    def __enter__(self) -> SimRover:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------------------------- internals
    def _collect_scan(self) -> None:
        """Wait for the sweep in flight, if any, and make it the pending scan."""
        if self._scan_future is not None:
            self._pending_scan = self._scan_future.result()
            self._scan_future = None

    def _wheel_force_nm(self, torque_nm: float) -> None:
        """Let the wheels roll freely against a drive friction ``torque_nm`` (N m)."""
        p.setJointMotorControlArray(self.body, self.joint_idx[:, 4].tolist(), p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * 4, forces=[torque_nm] * 4,
                                    physicsClientId=self.client)
        self._brake_rad = None

    def _world_from_rover_matrix(self) -> np.ndarray:
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        m = np.eye(4)
        m[:3, :3] = _rot(orn)
        m[:3, 3] = pos
        return m

    def _sample_imu(self) -> None:
        c = self.client
        v, w = p.getBaseVelocity(self.body, physicsClientId=c)
        v = np.asarray(v, float)
        dt = self.t_s - self._imu_last_t
        acc = (v - self._imu_last_v) / dt if dt > 1e-9 else np.zeros(3)
        self._imu_last_v, self._imu_last_t = v, self.t_s
        _, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        self._gyro, self._accel = self.imu.measure(_rot(orn).T, np.asarray(w, float), acc)

    def _steer_wrenches_rover(self, reactions: np.ndarray) -> np.ndarray:
        """(4, 6) force/torque the wheel assemblies put on the limbs at the steering joints, in R.

        pybullet reports each steering joint's reaction in the fork's (child) link frame as
        the wrench the parent exerts on the child; the sensor reads the opposite (the load
        on the chassis side), rotated into R.
        """
        c = self.client
        forks = self.joint_idx[:, 3].tolist()
        states = p.getLinkStates(self.body, forks, physicsClientId=c)
        _, base_orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        rover_from_world = _rot(base_orn).T
        out = np.zeros((4, 6))
        for i in range(4):
            rover_from_fork = rover_from_world @ _rot(states[i][5])
            out[i, :3] = -rover_from_fork @ reactions[i, :3]
            out[i, 3:] = -rover_from_fork @ reactions[i, 3:]
        return out
