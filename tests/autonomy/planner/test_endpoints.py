"""Endpoint checks: the nearest settleable pose, searched ring by ring."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import GoalNotTraversable
from server.autonomy.planner.endpoints import nearest_settleable, settle_endpoint
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.stand_layer import stand_layer_for
from server.autonomy.recovery import KeepOut
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap


def _brute_force(validity: StateValidity, x: float, y: float, radius: float,
                 yaws: int = 8) -> tuple[float, float, float] | None:
    """Settle every candidate of the 0.1 m grid and take the nearest valid one."""
    g = np.arange(-radius, radius + 1e-9, 0.1)
    gx, gy = np.meshgrid(g, g, indexing="ij")
    r = np.hypot(gx, gy).ravel()
    keep = r <= radius + 1e-9
    dx, dy, r = gx.ravel()[keep], gy.ravel()[keep], r[keep]
    a = np.linspace(-np.pi, np.pi, yaws, endpoint=False)
    px, py, pa = np.repeat(x + dx, yaws), np.repeat(y + dy, yaws), np.tile(a, dx.size)
    ok = validity.verdicts(px, py, pa)
    if not ok.any():
        return None
    dist = np.repeat(r, yaws)
    i = int(np.flatnonzero(ok)[np.argmin(dist[ok])])
    return float(px[i]), float(py[i]), float(pa[i])


@pytest.fixture(scope="module")
def validity(bumpy_map: TerrainMap) -> StateValidity:
    return StateValidity(Settler(bumpy_map, DEFAULT_SPEC), modes=1, single_mode="passive")


@settings(max_examples=12, deadline=None)
@given(x=st.floats(1.0, 9.0), y=st.floats(1.0, 9.0), radius=st.sampled_from([0.5, 1.0, 1.5]))
def test_ring_search_finds_the_same_pose_as_settling_every_candidate(
        validity: StateValidity, x: float, y: float, radius: float) -> None:
    got = nearest_settleable(validity, x, y, search_radius_m=radius)
    want = _brute_force(validity, x, y, radius)
    assert got == want


def test_ring_search_stops_early_when_a_pose_settles_nearby(validity: StateValidity) -> None:
    """On open ground the first ring holds a valid pose: far fewer settles than all rings."""
    ok = validity.verdicts(np.array([5.0]), np.array([5.0]), np.array([0.0]))
    x, y = (5.0, 5.0) if ok[0] else nearest_settleable(validity, 5.0, 5.0, 2.0)[:2]  # type: ignore[index]
    n0 = validity.settler.settles
    near = nearest_settleable(validity, x, y, search_radius_m=3.0)
    used = validity.settler.settles - n0
    assert near is not None
    assert np.hypot(near[0] - x, near[1] - y) < 0.5
    full = int((np.hypot(*np.meshgrid(np.arange(-3, 3.05, 0.1), np.arange(-3, 3.05, 0.1))) <= 3.0).sum()) * 8
    assert used < full / 10, (used, full)


def test_a_goal_in_a_keep_out_names_it_and_the_nearest_reachable_point() -> None:
    flat = TerrainMap.from_heightfield(np.zeros((161, 161)), 0.05)  # 8 m x 8 m at z = 0
    base = Settler(flat, DEFAULT_SPEC)
    view = base.with_keep_outs([KeepOut(5.0, 5.0, 0.9, 1.0, "hub_snag")])
    v = StateValidity(view, 2)
    stand_layer_for(view)  # held, as in a mission's replan
    assert settle_endpoint(StateValidity(base, 2), "goal 1", 5.0, 5.0, None, 0.0) is not None
    t0 = time.perf_counter()
    with pytest.raises(GoalNotTraversable) as err:
        settle_endpoint(v, "goal 1", 5.0, 5.0, None, 0.0, start_xy=(1.5, 1.5))
    assert time.perf_counter() - t0 < 5.0  # (< 1 s idle; a loose bound for a loaded machine)
    msg = str(err.value)
    assert "inside the keep-out at (5.00, 5.00), radius 0.90 m, placed after a hub_snag" in msg
    assert "the nearest reachable ground connected to the start is at" in msg
