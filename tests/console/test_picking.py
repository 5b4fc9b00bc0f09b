import numpy as np
import pytest

from server.console import GoalPicker, decimate_mesh, display_mesh
from server.sim.sites import generate_site


@pytest.fixture(scope="module")
def site():  # a small real site 1
    return generate_site(1, seed=3, size_m=8.0)


def test_click_ray_lands_on_terrain_under_the_cursor(site) -> None:
    picker = GoalPicker(site.vertices, site.triangles)
    # A slanted ray from a camera up and to the side, aimed at (4, 5, ~0).
    origin = np.array([-2.0, -1.0, 6.0])
    target_xy = np.array([4.0, 5.0])
    down = picker.pick((4.0, 5.0, 50.0), (0.0, 0.0, -1.0))
    assert down is not None
    target = np.array([*target_xy, down[2]])
    hit = picker.pick(tuple(origin), tuple(target - origin))
    assert hit is not None
    assert np.allclose(hit[:2], target_xy, atol=0.05)
    assert picker.pick((4.0, 5.0, 50.0), (0.0, 0.0, 1.0)) is None  # pointing at the sky
    assert picker.pick((4.0, 5.0, 50.0), (0.0, 0.0, 0.0)) is None  # degenerate ray
    assert picker.pick((float("nan"), 5.0, 50.0), (0.0, 0.0, -1.0)) is None


def test_decimation_keeps_bounds_and_reduces(site) -> None:
    v, t = decimate_mesh(site.vertices, site.triangles, cell_m=0.15)
    assert len(t) < len(site.triangles) / 4
    assert np.allclose(v[:, :2].min(axis=0), site.vertices[:, :2].min(axis=0), atol=0.16)
    assert np.allclose(v[:, :2].max(axis=0), site.vertices[:, :2].max(axis=0), atol=0.16)
    mesh = display_mesh(site.vertices, site.triangles, cell_m=0.15)
    assert mesh.visual.vertex_colors.shape == (len(mesh.vertices), 4)
    with pytest.raises(ValueError, match="positive"):
        decimate_mesh(site.vertices, site.triangles, cell_m=0.0)
