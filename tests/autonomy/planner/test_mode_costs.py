"""The planner's objective reads learned mode costs: the path, and so the mode driven, flips
where the learned costs say so (issue 21)."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.energy_model import (
    FEATURES,
    ClassCost,
    ModeCostModel,
    TerrainFeatureConfig,
)
from server.autonomy.energy_model.terrain_features import learned_cost_grid
from server.autonomy.path import Mode
from server.autonomy.planner import MotionChecker, Planner
from server.autonomy.terrain_map import TerrainMap

RES = 0.05


@pytest.fixture(scope="module")
def mound_map() -> TerrainMap:
    """7 m x 5 m, flat but for one smooth mound (0.3 m high, 1.2 m radius) at its centre:
    driving over it needs active suspension, driving round it does not."""
    lx, ly = 7.0, 5.0
    x, y = np.arange(int(lx / RES) + 1) * RES, np.arange(int(ly / RES) + 1) * RES
    xx, yy = np.meshgrid(x, y, indexing="ij")
    d = np.hypot(xx - lx / 2, yy - ly / 2)
    return TerrainMap.from_heightfield(np.where(d < 1.2, 0.3 * np.cos(0.5 * np.pi * d / 1.2) ** 2, 0.0), RES)


def slope_model(active_on_slopes: float, active_gentle: float = 500.0) -> ModeCostModel:
    """Passive 100 J/m everywhere; active ``active_gentle`` J/m on gentle ground and
    ``active_on_slopes`` J/m where the slope passes 4 degrees (roughness and nodules never
    count as high)."""
    classes = tuple(ClassCost(c, f"c{c}", 100.0, active_on_slopes if c & 4 else active_gentle, 3, 3)
                    for c in range(8))
    return ModeCostModel(dict(zip(FEATURES, (4.0, 10.0, 1e6), strict=True)),
                         TerrainFeatureConfig().to_dict(), classes, (100.0, 500.0))


def _plan(planner: Planner, model: ModeCostModel | None) -> tuple[int, float]:
    path = planner.plan((0.8, 2.5, 0.0), [(6.2, 2.5)], modes=2, stop_at_first=False, time_s=900.0,
                        max_motions=800, seed=1, mode_costs=model)
    active = sum(p.mode == Mode.ACTIVE for p in path.poses)
    return active, max(abs(p.pose.y - 2.5) for p in path.poses)


def test_the_chosen_mode_flips_where_the_learned_costs_say_so(mound_map: TerrainMap) -> None:
    planner = Planner(mound_map)
    active, off = _plan(planner, None)  # the fixed 5x: round the mound on locked limbs
    assert active == 0 and off > 1.0
    active, off = _plan(planner, slope_model(100.0))  # active suspension as cheap on slopes
    assert active > 0 and off < 0.3  # straight over it, in active suspension
    active, off = _plan(planner, slope_model(5000.0))  # and dearer there: round it again
    assert active == 0 and off > 1.0


def test_the_compiled_cost_is_the_reference_cost_on_a_learned_grid(mound_map: TerrainMap) -> None:
    planner = Planner(mound_map)
    grid = learned_cost_grid(slope_model(150.0), mound_map)
    assert grid.classes is not None and {0, 4} <= set(np.unique(grid.classes).tolist())
    checker = MotionChecker(planner.settler, 2, cost_grid=grid)
    fixed = MotionChecker(planner.settler, 2)
    s0, s1 = (1.5, 2.5, 0.0), (5.5, 2.5, 0.0)  # over the mound
    ok, cost, _ = checker.verdict(s0, s1)
    ref = checker.check_reference(s0, s1)
    assert ok and ref.valid and cost == pytest.approx(ref.cost, rel=1e-9)
    ok_fixed, cost_fixed, _ = fixed.verdict(s0, s1)
    # weights: passive 1 (100 J/m), active 5 on gentle ground, 1.5 on the slopes, so the
    # learned cost lies between the passive length and the fixed-5x cost
    assert ok_fixed and 4.0 < cost < cost_fixed
    with pytest.raises(ValueError, match=">= 1"):
        MotionChecker(planner.settler, 2, cost_grid=type(grid)(0.0, 0.0, 1.0, grid.weights * 0.5))


def test_both_modes_drive_active_suspension_where_it_costs_less(mound_map: TerrainMap) -> None:
    planner = Planner(mound_map)
    s0, s1 = (1.0, 0.8, 0.0), (6.0, 0.8, 0.0)  # flat ground beside the mound
    fixed = MotionChecker(planner.settler, 2).check(s0, s1)
    assert fixed.valid and not fixed.result.mode.any()  # locked limbs throughout
    cheap = MotionChecker(planner.settler, 2, cost_grid=learned_cost_grid(
        slope_model(100.0, active_gentle=80.0), mound_map))
    check = cheap.check(s0, s1)
    assert check.valid and check.result.mode.all()  # active suspension costs less here
    ok, cost, _ = cheap.verdict(s0, s1)
    assert ok and cost == pytest.approx(check.cost, rel=1e-9) and cost == pytest.approx(5.0, rel=0.01)
    one_mode = MotionChecker(planner.settler, 1, single_mode="passive", cost_grid=cheap.cost_grid)
    assert not one_mode.check(s0, s1).result.mode.any()  # locked limbs only stays locked
