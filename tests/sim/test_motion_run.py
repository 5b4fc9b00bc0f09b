"""Short motions driven in PyBullet on a crop of the site (headless, fixed seeds)."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC as SPEC
from server.sim.motion_run import crop_site, run_motion
from server.sim.site import FragilePatch
from server.sim.sites.scenarios import flat_site, step_site


def test_crop_keeps_coordinates_and_the_patches_inside() -> None:
    site = flat_site(8.0)
    site.fragile = (FragilePatch(2.0, 2.0, 0.3, 300.0, 0.1), FragilePatch(6.5, 6.5, 0.3, 300.0, 0.1))
    crop = crop_site(site, (1.0, 1.0), (4.0, 3.0))
    assert crop.vertices[:, 0].min() >= 0.95 and crop.vertices[:, 0].max() <= 4.05
    assert crop.vertices[:, 1].min() >= 0.95 and crop.vertices[:, 1].max() <= 3.05
    assert len(crop.triangles) == 2 * 60 * 40  # 3 m x 2 m of 5 cm cells, two triangles each
    assert crop.size_m == site.size_m and [fp.x for fp in crop.fragile] == [2.0]
    with pytest.raises(InvalidInput, match="xy_min < xy_max"):
        crop_site(site, (3.0, 1.0), (2.0, 3.0))
    with pytest.raises(InvalidInput, match="holds no terrain"):
        crop_site(site, (20.0, 20.0), (21.0, 21.0))


def test_flat_ground_is_driven_to_the_end() -> None:
    run = run_motion(flat_site(8.0), SPEC, (3.0, 4.0), (4.0, 4.5), "passive", seed=1)
    assert run.reached and run.progress_m == pytest.approx(run.length_m, abs=0.04)
    assert run.length_m == pytest.approx(np.hypot(1.0, 0.5))
    assert run.lateral_m < 0.05 and run.peak_tilt_deg < 2.0
    assert run.hub_contact_s == 0.0 and not run.hub_contact_at_start and run.collapses == 0
    assert run.monitor_kinds == [] and run.max_wheel_lift_m < 0.02
    assert run.sim_s < 2.0 * run.length_m / SPEC.drive_speed_nominal_mps


def test_a_30_cm_step_snags_the_locked_rover() -> None:
    # 0.3 m is twice the step a wheel climbs: the front hubs hit the face and the monitor
    # reports a hub snag; pushing on, the front wheels then scramble up (the motion's end has
    # the rear wheels still short of the face), so the run ends "reached" after a snag.
    run = run_motion(step_site(0.3, size_m=8.0), SPEC, (2.8, 4.0), (4.1, 4.0), "passive", seed=1)
    assert run.monitor_kinds == ["hub_snag"]
    assert run.hub_contact_s >= 0.2 and run.max_wheel_lift_m > 0.2 and run.peak_tilt_deg > 10.0
    assert run.sim_s > 1.3 / SPEC.drive_speed_nominal_mps + 3.0  # the stall window at least
    hubs = np.asarray(run.trace["hub"])
    assert np.all(np.abs(hubs[:, 0] - 3.3) < 0.1)  # R 0.7 m before the face: the front hubs at it


def test_bad_motions() -> None:
    site = flat_site(8.0)
    with pytest.raises(InvalidInput, match="at least 0.05 m"):
        run_motion(site, SPEC, (3.0, 3.0), (3.01, 3.0), "passive", seed=0)
    with pytest.raises(InvalidInput, match="finite"):
        run_motion(site, SPEC, (3.0, float("nan")), (4.0, 3.0), "passive", seed=0)


def test_a_tilted_set_down_on_a_ramp() -> None:
    from server.sim.sim_rover import SimRover
    from tests.sim.meshes import make_site

    res = 0.05
    n = 161
    slope = np.tan(np.radians(12.0))
    h = np.repeat((np.arange(n) * res * slope)[:, None], n, axis=1)  # rising along +x
    site = make_site(h, res)
    with SimRover(site, SPEC, start=(4.0, 4.0, 0.0), lidar=False, start_tilt_rad=(0.0, -np.radians(12.0))) as rover:
        _, pitch, _ = rover.truth().world_from_rover.rpy()
        assert np.degrees(pitch) == pytest.approx(-12.0, abs=1.0)
        assert rover.truth().in_contact.all() and not rover.hub_contacts().any()
    with pytest.raises(InvalidInput, match="start tilt"):
        SimRover(site, SPEC, start=(4.0, 4.0, 0.0), lidar=False, start_tilt_rad=(0.0, 2.0))
