"""The simulated world's truth for an observer's failure class (server.mission.failure_truth)."""

from __future__ import annotations

from server.autonomy.failure_monitor import FailureMonitor
from server.autonomy.mobility import MobilityController
from server.autonomy.path import Mode
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.mission.failure_truth import STUCK_KINDS, StuckTruth, observed_kind
from server.sim.mission_world import SimWorld
from server.sim.sim_rover import SimRover
from server.sim.site import Site
from server.sim.sites.scenarios import step_site
from tests.sim.meshes import box_mesh, flat, make_site


def _first_stuck(site: Site, mode: str, start: tuple[float, float, float]) -> tuple[str, str | None]:
    """(monitor's kind, observer's kind) of the first failure driving +x at 0.1 m/s."""
    world = SimWorld(site, SimRover(site, start=start, seed=3, lidar=False), None)
    assert isinstance(world, StuckTruth)
    ctrl, monitor, dt = MobilityController(SPEC), FailureMonitor(SPEC), 0.05
    try:
        assert not world.hub_touching()  # standing on flat ground
        for _ in range(int(25.0 / dt)):
            frame = world.rover.read()
            events = monitor.update(frame, world.truth().world_from_rover, commanded_vx_mps=0.1,
                                    commanded_wz_rad_s=0.0, mode=Mode(mode))
            if events:
                kind = events[0].kind.value
                return kind, observed_kind(kind, world)
            world.rover.command(ctrl.update(frame, 0.1, 0.0, Mode(mode), dt=dt))
            world.rover.step(dt)
    finally:
        world.close()
    raise AssertionError("the rover drove 25 s without a failure")


def test_a_wheel_against_a_face_is_not_a_hub_snag() -> None:
    """A 0.20 m vertical step (the locked-limb climb is 0.10 m): the monitor calls it a hub
    snag by its steering torque; no hub touches, so an observer calls it overhang/vertical."""
    site = step_site(SPEC.step_climb_passive_m + 0.10, size_m=12.0)
    kind, observed = _first_stuck(site, "passive", (float(site.stats["step_x_m"]) - 1.8, 6.0, 0.0))
    assert kind in STUCK_KINDS
    assert observed == "overhang_stuck"


def test_a_post_caught_by_the_hub_is_a_hub_snag() -> None:
    y_wheel = 4.0 + SPEC.footprint_array[0, 1]
    hub_in = y_wheel - SPEC.wheel_width_m / 2 - SPEC.hub_length_m
    post = box_mesh((3.6, hub_in + 0.01, -0.05), (3.64, hub_in + 0.05, 0.15))
    kind, observed = _first_stuck(make_site(flat(8.0, 0.1), 0.1, extra=[post]), "active",
                                  (2.5, 4.0, 0.0))
    assert kind == "hub_snag"
    assert observed == "hub_snag"


def test_the_operator_sets_the_rover_down_level_where_asked() -> None:
    """SimRover.place (via SimWorld.operator_reset): lifted from where it stood, the rover
    stands at the new (x, y, yaw) on all four wheels, limbs nominal; off the site it refuses."""
    import math

    import numpy as np
    import pytest

    from server.autonomy.errors import InvalidInput

    site = make_site(flat(8.0, 0.1), 0.1)
    world = SimWorld(site, SimRover(site, start=(4.0, 4.0, 0.0), seed=1, lidar=False), None)
    try:
        t0 = world.rover.t_s
        world.operator_reset(2.0, 5.5, 1.0)
        truth = world.truth()
        pose = truth.world_from_rover
        assert math.hypot(pose.x - 2.0, pose.y - 5.5) < 0.05
        assert abs(math.remainder(pose.yaw - 1.0, 2 * math.pi)) < 0.03
        roll, pitch, _ = pose.rpy()
        assert abs(roll) < 0.02 and abs(pitch) < 0.02
        assert bool(np.all(truth.in_contact))
        assert pose.z == pytest.approx(-SPEC.contact_z_nominal_m, abs=0.06)  # on flat z = 0
        assert world.rover.t_s > t0  # settling takes sim time
        assert world.rover.start == (2.0, 5.5, 1.0)
        for bad in ((9.0, 4.0, 0.0), (-0.1, 4.0, 0.0), (4.0, float("nan"), 0.0)):
            with pytest.raises(InvalidInput, match="on the site"):
                world.operator_reset(*bad)
    finally:
        world.close()
