import numpy as np
import pybullet as p
import pytest

from server.autonomy.errors import InvalidInput
from server.sim.site import FragilePatch
from server.sim.terrain_body import TerrainBody, tile_triangles
from tests.sim.meshes import flat, heightfield_mesh, make_site


def test_tiles_respect_vertex_limit_and_cover_all_triangles() -> None:
    v, t = heightfield_mesh(np.zeros((201, 201)), 0.05)
    tiles = tile_triangles(v, t, max_vertices=5000)
    assert len(tiles) > 4
    assert all(len(np.unique(t[i])) <= 5000 for i in tiles)
    assert sorted(np.concatenate(tiles).tolist()) == list(range(len(t)))


def test_fragile_patch_is_a_separate_lid_with_a_pit() -> None:
    fp = FragilePatch(x=3.0, y=3.0, radius_m=0.4, break_load_n=100.0, depth_m=0.2)
    site = make_site(flat(6.0, 0.1), 0.1, fragile=(fp,))
    c = p.connect(p.DIRECT)
    try:
        tb = TerrainBody(c, site, 0.9)
        assert tb.lid_ids[0] is not None and len(tb.pit_ids) == 1
        hit = p.rayTest([3.0, 3.0, 1.0], [3.0, 3.0, -1.0], physicsClientId=c)[0]
        assert hit[0] == tb.lid_ids[0] and hit[3][2] == pytest.approx(0.0, abs=1e-6)
        p.removeBody(tb.lid_ids[0], physicsClientId=c)
        hit = p.rayTest([3.0, 3.0, 1.0], [3.0, 3.0, -1.0], physicsClientId=c)[0]
        assert hit[0] == tb.pit_ids[0] and hit[3][2] == pytest.approx(-0.2, abs=1e-6)
        empty = make_site(flat(6.0, 0.1), 0.1)
        empty.triangles = np.zeros((0, 3), np.int32)
        with pytest.raises(InvalidInput):
            TerrainBody(c, empty, 0.9)
    finally:
        p.disconnect(c)
