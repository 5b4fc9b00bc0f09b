"""The stand layer: what it holds, its cache file and key, and the goal check's hint."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from server.autonomy.errors import GoalNotTraversable, InvalidInput
from server.autonomy.mode_policy import ModePolicy
from server.autonomy.planner.endpoints import settle_endpoint
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.stand_layer import (
    LAYER_FILE,
    StandLayer,
    StandLayerConfig,
    build_stand_layer,
    stand_layer_for,
)
from server.autonomy.recovery import KeepOut, apply_keep_outs
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.settle_types import SettleReason
from server.autonomy.terrain_map import TerrainMap

RES = 0.05


def _block_map(height_m: float = 1.5) -> TerrainMap:
    """8 m x 8 m flat ground with a ``height_m`` block over x, y in [3.5, 6.5]."""
    n = int(round(8.0 / RES)) + 1
    h = np.zeros((n, n))
    x = np.arange(n) * RES
    inside = (x >= 3.5) & (x <= 6.5)
    h[np.ix_(inside, inside)] = height_m
    return TerrainMap.from_heightfield(h, RES)


@pytest.fixture(scope="module")
def block() -> TerrainMap:
    return _block_map()


def test_ground_and_block_top_stand_the_block_rim_does_not(block: TerrainMap) -> None:
    s = Settler(block, DEFAULT_SPEC)
    layer = build_stand_layer(s)
    mask = layer.stand_mask()
    i, j = layer.cell_of(np.array([1.5, 5.0, 3.5]), np.array([1.5, 5.0, 5.0]))
    assert mask[i[0], j[0]] and mask[i[1], j[1]]  # open ground, the block's top
    assert not mask[i[2], j[2]]  # straddling the block's 1.5 m edge
    assert layer.reason.shape == (*mask.shape, 8) and layer.nbytes == 2 * layer.reason.size
    ok = layer.reason == SettleReason.OK
    assert 0.3 < ok.mean() < 0.9
    # Every cell centre at every yaw is what the settler says there.
    k = (5, 7, 3)
    x0, y0 = layer.origin_xy + np.array(k[:2]) * layer.cell_m
    assert s.settle(np.array([x0]), np.array([y0]), np.array([layer.yaw_values[k[2]]])).reason[0] == layer.reason[k]


def test_nearest_standable_respects_connection_to_the_start(block: TerrainMap) -> None:
    layer = build_stand_layer(Settler(block, DEFAULT_SPEC))
    on_rim = (3.6, 5.0)
    anywhere = layer.nearest_standable(*on_rim)
    from_ground = layer.nearest_standable(*on_rim, connected_to=(1.0, 1.0))
    assert anywhere is not None and from_ground is not None
    assert from_ground[0] < 3.5 - 0.3  # off the block, on the ground the start stands on
    assert np.hypot(anywhere[0] - on_rim[0], anywhere[1] - on_rim[1]) <= np.hypot(
        from_ground[0] - on_rim[0], from_ground[1] - on_rim[1])
    assert layer.near_standable(np.array([1.0, 5.0]), np.array([1.0, 5.0])).all()


def test_layer_is_cached_with_the_map_and_a_rebuilt_map_gets_a_new_one(tmp_path: Path) -> None:
    m1 = _block_map(1.5)
    m1.metadata["cache_dir"] = str(tmp_path)
    l1 = stand_layer_for(Settler(m1, DEFAULT_SPEC))
    assert (tmp_path / LAYER_FILE).is_file() and l1.build_s > 0
    again = stand_layer_for(Settler(m1, DEFAULT_SPEC))  # a new Settler: read from the folder
    assert again.key == l1.key and again.build_s == 0.0
    np.testing.assert_array_equal(again.reason, l1.reason)
    m2 = _block_map(0.1)  # the map rebuilt in the same folder, with different terrain
    m2.metadata["cache_dir"] = str(tmp_path)
    l2 = stand_layer_for(Settler(m2, DEFAULT_SPEC))
    assert l2.key != l1.key and l2.build_s > 0
    assert l2.stand_mask().sum() > l1.stand_mask().sum()  # a 0.1 m block's rim stands
    s3 = Settler(m2, DEFAULT_SPEC)
    assert stand_layer_for(s3).key == l2.key  # the file now holds the new layer


def test_goal_far_from_standable_ground_names_the_reason_and_reachable_ground(block: TerrainMap) -> None:
    validity = StateValidity(Settler(block, DEFAULT_SPEC), 2)
    stand_layer_for(validity.settler)
    t0 = time.perf_counter()
    with pytest.raises(GoalNotTraversable) as err:
        settle_endpoint(validity, "goal 1", 3.5, 5.0, 0.0, 0.0, start_xy=(1.0, 1.0))
    assert time.perf_counter() - t0 < 5.0
    msg = str(err.value)
    assert "cannot be settled" in msg and "reachable ground connected to the start" in msg
    assert validity.policy is ModePolicy.BOTH


def test_bad_layer_grid_is_rejected(block: TerrainMap) -> None:
    with pytest.raises(InvalidInput, match="cell_m"):
        build_stand_layer(Settler(block, DEFAULT_SPEC), StandLayerConfig(cell_m=0.0))


def test_keep_outs_patch_the_layer_as_a_rebuild_on_the_map_copy(tmp_path: Path) -> None:
    m = _block_map(0.3)
    m.metadata["cache_dir"] = str(tmp_path)
    base = Settler(m, DEFAULT_SPEC)
    layer = stand_layer_for(base)
    kos = (KeepOut(2.0, 2.0, 0.5, 0.9, "hub_snag"), KeepOut(6.8, 3.0, 0.4, 1.2, "hub_snag"))
    view = base.with_keep_outs(kos)
    patched = stand_layer_for(view)
    rebuilt = build_stand_layer(Settler(apply_keep_outs(m, kos), DEFAULT_SPEC))
    np.testing.assert_array_equal(patched.reason, rebuilt.reason)
    np.testing.assert_array_equal(patched.mode, rebuilt.mode)
    assert (patched.stand_mask() != layer.stand_mask()).sum() > 10  # the keep-outs matter
    assert patched.key != layer.key and stand_layer_for(view) is patched
    assert _cached_key(tmp_path) == layer.key  # the cached file stays the map's own


def _cached_key(folder: Path) -> str:
    return StandLayer.load(folder / LAYER_FILE).key
