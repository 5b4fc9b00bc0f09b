"""Tests of server/sim/sites/scenarios.py: flat, step, undercut and nodule-field sites."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.sim.raycast import MeshRaycaster
from server.sim.sites.scenarios import flat_site, nodule_field_site, step_site, undercut_site


def _ray(site, origin, direction):
    t, n = MeshRaycaster(site.vertices, site.triangles).cast([origin], [direction])
    return float(t[0]), n[0]


def test_flat_site():
    s = flat_site(8.0, height_m=0.2)
    assert s.site_id == 0 and s.stats["scenario"] == "flat"
    assert s.vertices.shape == (161 * 161, 3)
    np.testing.assert_array_equal(s.vertices[:, 2], 0.2)
    t, n = _ray(s, [4.0, 4.0, 2.0], [0, 0, -1])
    assert t == pytest.approx(1.8, abs=1e-5) and n[2] == pytest.approx(1.0)
    assert s.mission is not None and s.mission.start[0] >= 2.0


@settings(max_examples=8, deadline=None)
@given(h=st.floats(-0.6, 0.6).filter(lambda v: abs(v) > 0.02))
def test_step_site_has_a_vertical_face(h):
    s = step_site(h, size_m=8.0, resolution_m=0.1)
    x0 = s.stats["step_x_m"]
    assert x0 == pytest.approx(4.0)
    z_mid = 0.5 * h
    # A horizontal ray along +x (step up) or -x (step down) at mid-height meets the face at x0.
    sign = 1.0 if h > 0 else -1.0
    t, n = _ray(s, [x0 - 2.0 * sign, 4.0, z_mid], [sign, 0, 0])
    assert t == pytest.approx(2.0, abs=1e-4)
    assert n[0] == pytest.approx(-sign, abs=1e-6)  # face normal points back at the ray
    hf = s.heightfield_m
    assert hf[0, 0] == 0.0 and hf[-1, 0] == pytest.approx(h)


def test_step_site_for_a_0p3_m_step_and_mission():
    s = step_site(0.3)
    m = s.mission
    assert m is not None and m.start[0] < s.stats["step_x_m"] < m.goals[0][0]
    t, _ = _ray(s, [m.goals[0][0], 5.0, 1.0], [0, 0, -1])
    assert 1.0 - t == pytest.approx(0.3, abs=1e-5)


def test_undercut_site_wheel_gets_under_from_one_side_and_climbs_from_the_other():
    s = undercut_site()
    st_ = s.stats
    r = DEFAULT_SPEC.wheel_radius_m
    c = s.size_m / 2
    face, edge, cl, top = st_["face_x_m"], st_["edge_x_m"], st_["clearance_m"], st_["plateau_height_m"]
    assert r < cl < 2 * r < top  # the edge is above the wheel centre, below the wheel top
    assert st_["overhang_count"] == 1
    assert st_["overhang_area_m2"] == pytest.approx(0.45 * 4.0, rel=0.1)
    start = st_["under_side_start"]
    # From the low side at wheel-centre height the ray passes under the plate to the face ...
    t, _ = _ray(s, [start[0], c, r], [1, 0, 0])
    assert start[0] + t == pytest.approx(face, abs=1e-4)
    # ... while at the wheel's top it hits the plate edge first.
    t, n = _ray(s, [start[0], c, 0.95 * 2 * r], [1, 0, 0])
    assert start[0] + t == pytest.approx(edge, abs=1e-4) and n[0] == pytest.approx(-1.0)
    # The plate is real 3-D geometry: top seen from above, air and ground below it.
    t, _ = _ray(s, [edge + 0.1, c, 2.0], [0, 0, -1])
    assert 2.0 - t == pytest.approx(top, abs=1e-5)
    t, _ = _ray(s, [edge + 0.1, c, 0.01], [0, 0, 1])
    assert 0.01 + t == pytest.approx(cl, abs=1e-5)
    t, _ = _ray(s, [edge + 0.1, c, cl - 0.01], [0, 0, -1])
    assert cl - 0.01 - t == pytest.approx(0.0, abs=1e-5)
    # From the far side the ground ramps up gently (climbable) to the plateau.
    a, b = st_["ramp_x_m"]
    slope = np.degrees(np.arctan(top / (b - a)))
    assert slope < 15.0
    t, n = _ray(s, [0.5 * (a + b), c, 1.0], [0, 0, -1])
    assert n[2] > np.cos(np.radians(15.0))
    assert s.mission is not None and s.mission.start[0] >= 2.0 and s.mission.goals[0][0] <= s.size_m - 2.0


def test_nodule_field_is_seeded_and_clear_at_start_and_goal():
    a = nodule_field_site(10.0, density_per_m2=0.8, seed=3)
    b = nodule_field_site(10.0, density_per_m2=0.8, seed=3)
    c = nodule_field_site(10.0, density_per_m2=0.8, seed=4)
    assert a.stats["mesh_sha256"] == b.stats["mesh_sha256"] != c.stats["mesh_sha256"]
    assert 0.3 < a.stats["nodule_density_per_m2"] < 1.0
    assert 0.1 <= a.stats["nodule_height_m_max"] <= 0.3
    hf, res = a.heightfield_m, a.resolution_m
    for x, y in [a.mission.start[:2], a.mission.goals[0]]:
        i, j = int(round(x / res)), int(round(y / res))
        assert np.abs(hf[i - 10 : i + 11, j - 10 : j + 11]).max() == 0.0


@pytest.mark.parametrize(
    "make",
    [lambda: flat_site(2.0), lambda: step_site(3.0), lambda: step_site(0.3, size_m=500.0),
     lambda: undercut_site(clearance_m=-0.1), lambda: undercut_site(size_m=10.0, width_m=9.5),
     lambda: nodule_field_site(density_per_m2=-1.0), lambda: nodule_field_site(height_m=(0.5, 0.1))],
)
def test_scenarios_reject_bad_arguments(make):
    with pytest.raises(InvalidInput):
        make()
