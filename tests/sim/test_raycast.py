import numpy as np
import pytest

from server.sim.raycast import MeshRaycaster


def _plane(z: float = 0.5) -> MeshRaycaster:
    v = np.array([[-10, -10, z], [10, -10, z], [10, 10, z], [-10, 10, z]], float)
    t = np.array([[0, 1, 2], [0, 2, 3]])
    return MeshRaycaster(v, t)


def test_cast_down_hits_plane_at_its_height() -> None:
    rc = _plane(0.5)
    o = np.array([[0.0, 0.0, 2.0], [3.0, -2.0, 1.0], [0.0, 0.0, 2.0]])
    d = np.array([[0, 0, -1.0], [0, 0, -2.0], [0, 0, 1.0]])
    t, n = rc.cast(o, d)
    assert t[0] == pytest.approx(1.5, abs=1e-5)
    assert t[1] == pytest.approx(0.5, abs=1e-5)
    assert np.isinf(t[2]) and np.all(n[2] == 0)
    assert abs(n[0, 2]) == pytest.approx(1.0)
    assert rc.distance(np.array([[1.0, 1.0, 3.0]]))[0] == pytest.approx(2.5, abs=1e-5)


def test_max_range_and_empty_mesh() -> None:
    t, _ = _plane(0.0).cast(np.array([[0, 0, 5.0]]), np.array([[0, 0, -1.0]]), max_range_m=4.0)
    assert np.isinf(t[0])
    with pytest.raises(ValueError, match="non-empty"):
        MeshRaycaster(np.zeros((0, 3)), np.zeros((0, 3), int))
