"""Start-up relocalization on small versions of the three generated sites (survey maps)."""

import numpy as np
import pytest

from server.autonomy.localization import GlobalRegistrar, SlamConfig, scan_to_rover
from server.autonomy.localization.se3 import inverse, rotation_angle
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.sim.kinematic_drive import KinematicDrive
from server.sim.site_map import build_site_map
from server.sim.sites import generate_site
from server.sim.slam_bench import offset_pose

CFG = SlamConfig()


@pytest.fixture(scope="module", params=[1, 2, 3], ids=["benign", "rough", "ridges"])
def site_case(request):
    site = generate_site(request.param, seed=0, size_m=16.0)
    tmap = build_site_map(site, resolution_m=0.1).tmap
    reg = GlobalRegistrar(tmap.surface_points, CFG, tmap.surface_normals)
    drive = KinematicDrive(DEFAULT_SPEC, site.vertices, site.triangles, seed=0)
    x, y, yaw = site.mission.start
    pose = drive.pose_at(x, y, yaw)
    pts = scan_to_rover(drive.lidar.scan(pose, 0.0).points_sensor,
                        DEFAULT_SPEC.lidar.mount_in_rover_m, CFG.min_range_m, CFG.max_range_m)
    return request.param, reg, pose, pts


@pytest.mark.parametrize("bearing, sign", [(2.0, 1), (-1.0, -1)])
def test_relocalizes_from_1m_10deg_on_every_site(site_case, bearing, sign) -> None:
    site_id, reg, pose, pts = site_case
    fix = reg.relocalize(pts, offset_pose(pose, 1.0, bearing, sign * np.radians(10.0)))
    err = inverse(pose) @ fix.world_from_rover
    print(f"site {site_id}: accepted {fix.accepted} ({fix.reason}), error "
          f"{np.linalg.norm(err[:3, 3]):.3f} m, trunc rms {fix.registration.truncated_rms_m:.4f}")
    assert fix.accepted, f"site {site_id}: {fix.reason}"
    assert np.linalg.norm(err[:3, 3]) < 0.05
    assert rotation_angle(err[:3, :3]) < np.radians(1.0)


def test_reports_failure_from_5m_90deg_on_every_site(site_case) -> None:
    site_id, reg, pose, pts = site_case
    fix = reg.relocalize(pts, offset_pose(pose, 5.0, 0.5, np.radians(90.0)))
    err = np.linalg.norm(fix.world_from_rover[:3, 3] - pose[:3, 3])
    print(f"site {site_id}: 5 m / 90 deg -> accepted {fix.accepted} ({fix.reason}), "
          f"best candidate {err:.2f} m off")
    assert not fix.accepted, f"site {site_id}: accepted a pose {err:.2f} m off"
