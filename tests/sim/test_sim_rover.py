"""The PyBullet rover: settling, sensors, determinism (headless, fixed seeds, short runs)."""

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_io import JointCommand, RoverIO
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.sim.sim_rover import SimRover
from tests.sim.meshes import flat, make_site


def _drive(rover: SimRover, seconds: float, wheel_rad_s: float) -> list[np.ndarray]:
    cmd = JointCommand(wheel_speeds_rad_s=np.full(4, wheel_rad_s))
    track = []
    for _ in range(int(seconds / 0.05)):
        rover.command(cmd)
        rover.step(0.05)
        track.append(rover.truth().world_from_rover.position.copy())
    return track


def test_settles_level_with_weight_on_the_force_sensors() -> None:
    site = make_site(flat(8.0, 0.1), 0.1)
    with SimRover(site, start=(4.0, 4.0, 0.3), seed=1, lidar=False) as rover:
        assert isinstance(rover, RoverIO)
        f = rover.read()
        tr = rover.truth()
        roll, pitch, yaw = tr.world_from_rover.rpy()
        assert abs(roll) < 0.01 and abs(pitch) < 0.01 and yaw == pytest.approx(0.3, abs=0.01)
        assert tr.world_from_rover.z == pytest.approx(-SPEC.contact_z_nominal_m, abs=0.02)
        assert tr.in_contact.all()
        carried = (SPEC.total_mass_kg - 4 * SPEC.mass_below_force_sensor_kg) * 9.81
        assert f.wheel_wrenches_rover[:, 2].sum() == pytest.approx(carried, rel=0.03)
        assert np.abs(f.wheel_wrenches_rover[:, :2].sum(axis=0)).max() < 5.0
        assert f.accel_m_s2[2] == pytest.approx(9.81, abs=0.3)
        assert np.allclose(f.motor_currents_a, f.joint_torques_nm / 8.0 * np.array([1, 1, 1, 4, 5 / 3]), atol=1e-9)


def test_drives_straight_and_is_deterministic() -> None:
    site = make_site(flat(8.0, 0.1), 0.1)
    runs = []
    for _ in range(2):
        with SimRover(site, start=(3.0, 4.0, 0.0), seed=7, lidar=False) as rover:
            runs.append(np.array(_drive(rover, 3.0, 0.8)))
            frame = rover.read()
            runs.append(frame.gyro_rad_s)
    assert np.array_equal(runs[0], runs[2]) and np.array_equal(runs[1], runs[3])
    dx = runs[0][-1, 0] - 3.0
    print(f"drove {dx:.3f} m in 3 s at 0.1 m/s wheel speed")
    assert 0.25 < dx < 0.31
    assert abs(runs[0][-1, 1] - 4.0) < 0.02


def test_lidar_sweeps_come_at_10_hz_in_the_frame_of_their_pose() -> None:
    """The sweep cast on the worker thread is the one LidarModel.scan gives at that pose."""
    from server.sim.lidar import LidarModel

    site = make_site(flat(8.0, 0.1), 0.1)
    with SimRover(site, start=(4.0, 4.0, 0.0), seed=5, lidar=True) as rover:
        ref = LidarModel(SPEC, site.vertices, site.triangles, seed=5)
        got = []
        for _ in range(6):
            pose = None
            rover.step(1.0 / 240.0)  # the sweep is taken at the first physics step of a tick
            if rover._scan_future is not None:
                pose = rover._world_from_rover_matrix()
            rover.step(0.05 - 1.0 / 240.0)
            f = rover.read()
            got.append(f.lidar is not None)
            if f.lidar is not None:
                assert pose is not None
                assert np.array_equal(f.lidar.points_sensor, ref.scan(pose, f.lidar.t_s).points_sensor)
                assert f.lidar.points_sensor.shape[0] > 10_000
    assert got == [True, False] * 3


def test_passive_stance_on_flat_ground_carries_its_weight_without_winding_up() -> None:
    """Limbs locked, wheels braked, 4 s: the joints carry the weight well under their
    limits and the four wheels share it (no wheel creep winding up internal torques)."""
    from server.autonomy.mobility import MobilityController

    site = make_site(flat(8.0, 0.1), 0.1)
    ctrl = MobilityController(SPEC)
    peak = np.zeros((4, 5))
    with SimRover(site, start=(4.0, 4.0, 0.2), seed=1, lidar=False) as rover:
        for _ in range(int(4.0 / 0.05)):
            f = rover.read()
            rover.command(ctrl.update(f, 0.0, 0.0, "passive", dt=0.05))
            rover.step(0.05)
            peak = np.maximum(peak, np.abs(f.joint_torques_nm))
        f = rover.read()
        tr = rover.truth()
    loads = f.wheel_wrenches_rover[:, 2]
    print(f"passive stance: peak limb torques {peak[:, :3].max(axis=1).round(1)} N m, "
          f"peak wheel torques {peak[:, 4].round(2)} N m, wheel loads {loads.round(1)} N")
    assert peak[:, :3].max() < 0.2 * SPEC.limb_torque_limit_nm
    assert peak[:, 4].max() < 0.1 * SPEC.wheel_torque_limit_nm
    assert loads.max() - loads.min() < 0.15 * loads.mean()
    assert tr.in_contact.all()


def test_bad_start_and_dt() -> None:
    site = make_site(flat(8.0, 0.1), 0.1)
    with pytest.raises(InvalidInput, match="outside the site"):
        SimRover(site, start=(20.0, 4.0, 0.0), lidar=False)
    with SimRover(site, start=(4.0, 4.0, 0.0), lidar=False, settle=False) as rover, pytest.raises(InvalidInput):
        rover.step(-1.0)


def test_hub_snag_on_a_post_beside_the_wheel_is_detected() -> None:
    """A narrow post at hub height, inside the front-left wheel's track: the hub catches it."""
    from server.sim.drive import run_drive
    from tests.sim.meshes import box_mesh

    y_wheel = 4.0 + SPEC.footprint_array[0, 1]
    hub_in = y_wheel - SPEC.wheel_width_m / 2 - SPEC.hub_length_m
    post = box_mesh((3.6, hub_in + 0.01, -0.05), (3.64, hub_in + 0.05, 0.15))
    site = make_site(flat(8.0, 0.1), 0.1, extra=[post])
    r = run_drive(site, "active", 14.0, 0.1, start=(2.5, 4.0, 0.0), seed=3, stop_on_failure=True)
    kinds = [f["kind"] for f in r.failures]
    print(f"hub snag run: moved {r.displacement_m[0]:.2f} m, hub touched {r.peak_hub_contact}, events {r.failures}")
    assert r.peak_hub_contact
    assert kinds == ["hub_snag"]
    ev = r.failures[0]
    assert 3.0 < float(ev["x"]) + SPEC.footprint_array[0, 0] < 3.8  # where the post is
    assert r.displacement_m[0] < 0.7


def test_collapse_of_a_fragile_patch_is_detected() -> None:
    from server.sim.drive import run_drive
    from server.sim.site import FragilePatch

    y_wheel = 4.0 + SPEC.footprint_array[0, 1]
    patch = FragilePatch(x=3.6, y=y_wheel, radius_m=0.3, break_load_n=150.0, depth_m=0.15)
    site = make_site(flat(8.0, 0.1), 0.1, fragile=(patch,))
    r = run_drive(site, "passive", 9.0, 0.1, start=(2.5, 4.0, 0.0), seed=4)
    kinds = [f["kind"] for f in r.failures]
    print(f"collapse run: collapses {r.collapses}, events {r.failures}, peak roll {r.peak_roll_deg:.1f} deg")
    assert r.collapses == 1
    assert "collapse" in kinds
    ev = next(f for f in r.failures if f["kind"] == "collapse")
    assert "limb 1" in str(ev["detail"])


def _report(name: str, r: object) -> None:
    d = r.to_dict()  # type: ignore[attr-defined]
    keys = ("displacement_m", "peak_roll_deg", "peak_pitch_deg", "min_wheels_in_contact", "wheel_lift_s", "rtf")
    print(f"{name}: " + ", ".join(f"{k}={d[k]}" for k in keys) + f", failures={[f['kind'] for f in d['failures']]}")


def test_active_suspension_over_a_03_m_step_stays_level_and_locked_limbs_do_not() -> None:
    """0.3 m step (2.4 wheel radii) taken at 29 deg so the wheels meet it one at a time."""
    from server.sim.drive import run_drive
    from tests.sim.meshes import step

    site = make_site(step(12.0, 0.1, 6.0, 0.3), 0.1)
    start = (4.4, 5.0, 0.5)
    active = run_drive(site, "active", 50.0, 0.1, start=start, seed=0)
    _report("step active", active)
    assert min(active.final_contacts_z) > 0.25  # all four wheels up on the step
    assert active.peak_roll_deg < 5.0 and active.peak_pitch_deg < 5.0
    assert active.min_wheels_in_contact == 4
    passive = run_drive(site, "passive", 20.0, 0.1, start=start, seed=0)
    _report("step passive", passive)
    assert max(passive.peak_roll_deg, passive.peak_pitch_deg) > 10.0 or passive.min_wheels_in_contact < 4


def test_active_suspension_over_nodules_stays_level_and_locked_limbs_do_not() -> None:
    from server.sim.drive import run_drive
    from server.sim.sites.scenarios import nodule_field_site

    site = nodule_field_site(12.0, seed=0)
    start = (3.6, 6.0, 0.0)  # the wheels meet nodules of 0.1-0.3 m on both sides
    active = run_drive(site, "active", 22.0, 0.1, start=start, seed=0)
    _report("nodules active", active)
    assert active.displacement_m[0] > 1.8
    assert active.peak_roll_deg < 5.0 and active.peak_pitch_deg < 5.0
    assert active.min_wheels_in_contact == 4
    passive = run_drive(site, "passive", 22.0, 0.1, start=start, seed=0)
    _report("nodules passive", passive)
    assert max(passive.peak_roll_deg, passive.peak_pitch_deg) > 10.0 or passive.min_wheels_in_contact < 4


def test_energy_on_flat_ground_matches_a_hand_computation() -> None:
    """Eq. (2) from the simulated currents and joint rates, summed by hand joint by joint."""
    from server.autonomy.energy import EnergyMeter
    from server.autonomy.mobility import MobilityController

    site = make_site(flat(8.0, 0.1), 0.1)
    meter = EnergyMeter(SPEC)
    ctrl = MobilityController(SPEC)
    hand = 0.0
    motors = [SPEC.limb_motor] * 3 + [SPEC.steering_motor, SPEC.drive_motor]
    dt = 0.05
    with SimRover(site, start=(3.0, 4.0, 0.0), seed=2, lidar=False) as rover:
        x0 = rover.truth().world_from_rover.x
        for _ in range(int(4.0 / dt)):
            f = rover.read()
            meter.add(f, dt)
            for i in range(4):
                for j, m in enumerate(motors):
                    cur = f.joint_torques_nm[i, j] / (m.k_emf_vs_per_rad * m.gear_ratio)
                    hand += (cur * cur * m.resistance_ohm
                             + cur * m.k_emf_vs_per_rad * m.gear_ratio * f.joint_velocities_rad_s[i, j]) * dt
            rover.command(ctrl.update(f, 0.1, 0.0, "passive", dt=dt))
            rover.step(dt)
        dist = rover.truth().world_from_rover.x - x0
    print(f"flat passive: {dist:.3f} m, eq. (2) {meter.total_j:.1f} J (hand {hand:.1f} J), "
          f"{meter.kj_per_m(dist):.3f} kJ/m, hotel {meter.hotel_j:.0f} J")
    assert meter.total_j == pytest.approx(hand, rel=1e-9)
    assert meter.hotel_j == pytest.approx(880.0 * 4.0)
    assert 0.3 < dist < 0.42 and meter.total_j > 0.0
    # Drive joints do positive work on flat ground; holding the limbs costs only I^2 w.
    assert meter.per_joint_j[:, 4].sum() > 0.0 and np.all(meter.per_joint_j[:, :3] >= 0.0)


def test_active_drive_is_deterministic_per_seed() -> None:
    from server.sim.drive import run_drive
    from server.sim.sites.scenarios import nodule_field_site

    site = nodule_field_site(8.0, seed=1)
    traces: list[list[dict[str, float]]] = [[], [], []]
    for trace, seed in zip(traces, (5, 5, 6), strict=True):
        run_drive(site, "active", 3.0, 0.1, seed=seed, trace=trace)
    assert traces[0] == traces[1]
    assert traces[0] != traces[2]  # the IMU noise and bias come from the seed


def test_truth_is_cached_per_step_as_copies() -> None:
    site = make_site(flat(8.0, 0.1), 0.1)
    with SimRover(site, start=(4.0, 4.0, 0.0), seed=2, lidar=False) as rover:
        rover.command(JointCommand(wheel_speeds_rad_s=np.full(4, 1.0)))
        a = rover.truth()
        a.contacts_world[:] = 99.0  # a caller scribbling on its copy
        b = rover.truth()
        assert b.t_s == a.t_s and np.all(b.contacts_world < 10.0) and b.in_contact.all()
        rover.step(0.5)
        c = rover.truth()
        assert c.t_s > b.t_s and c.world_from_rover.x > b.world_from_rover.x + 0.01
