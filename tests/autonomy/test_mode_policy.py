"""Mode policies: both modes, passive only, active suspension only (the paper's single mode)."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.errors import InvalidInput
from server.autonomy.mode_policy import ModePolicy
from server.autonomy.path import Mode
from server.autonomy.settle_types import MODE_ACTIVE, MODE_PASSIVE
from server.autonomy.terrain_map import TerrainMap


def test_from_modes_maps_modes_and_single_mode() -> None:
    assert ModePolicy.from_modes(2) is ModePolicy.BOTH
    assert ModePolicy.from_modes(2, "active") is ModePolicy.BOTH
    assert ModePolicy.from_modes(1) is ModePolicy.ACTIVE_ONLY  # DEFAULT_SINGLE_MODE
    assert ModePolicy.from_modes(1, "passive") is ModePolicy.PASSIVE_ONLY
    assert ModePolicy.from_modes(1, "active") is ModePolicy.ACTIVE_ONLY


@pytest.mark.parametrize(("modes", "single", "needle"), [
    (3, "passive", "modes must be 1"), (0, "active", "modes must be 1"),
    (1, "both", "single_mode must be one of"), (1, "Active", "single_mode must be one of"),
])
def test_bad_modes_or_single_mode_raise_invalid_input(modes: int, single: str, needle: str) -> None:
    with pytest.raises(InvalidInput, match=needle):
        ModePolicy.from_modes(modes, single)


def test_allowed_and_driven_modes_per_policy() -> None:
    ok = np.array([True, True, False, False])
    mode = np.array([MODE_PASSIVE, MODE_ACTIVE, MODE_PASSIVE, MODE_ACTIVE], dtype=np.int8)
    assert ModePolicy.BOTH.allowed(ok, mode).tolist() == [True, True, False, False]
    assert ModePolicy.PASSIVE_ONLY.allowed(ok, mode).tolist() == [True, False, False, False]
    assert ModePolicy.ACTIVE_ONLY.allowed(ok, mode).tolist() == [True, True, False, False]
    assert ModePolicy.BOTH.driven(mode).tolist() == mode.tolist()
    assert ModePolicy.PASSIVE_ONLY.driven(mode).tolist() == mode.tolist()
    assert ModePolicy.ACTIVE_ONLY.driven(mode).tolist() == [MODE_ACTIVE] * 4


@pytest.fixture(scope="module")
def site2_map() -> TerrainMap:
    from server.sim.site_map import load_or_build_site_map

    return load_or_build_site_map(2, seed=0, size_m=16.0)


def test_active_only_plan_crosses_rough_ground_in_active_suspension(site2_map: TerrainMap) -> None:
    """On site 2, find motions a passive rover cannot drive but an active one can.

    The active-only plan of such a query is exact, every pose is active and settles, and its
    cost is the active weight times the chassis distance of its straight parts (every metre
    costs the same). The passive-only checker rejects the direct motion.
    """
    from server.autonomy.planner import MotionChecker, Planner

    planner = Planner(site2_map)
    passive = MotionChecker(planner.settler, 1, planner.motion_config, single_mode="passive")
    active = MotionChecker(planner.settler, 1, planner.motion_config, single_mode="active")
    both = MotionChecker(planner.settler, 2, planner.motion_config)
    rng = np.random.default_rng(3)
    query = None
    for _ in range(400):
        s = (*rng.uniform(3.0, 13.0, 2), float(rng.uniform(-np.pi, np.pi)))
        heading = float(rng.uniform(-np.pi, np.pi))
        g = (s[0] + 2.5 * np.cos(heading), s[1] + 2.5 * np.sin(heading), heading)
        if active.evaluate(s, g)[0] and not passive.evaluate(s, g)[0]:
            query = (s, g)
            break
    assert query is not None, "site 2 should hold motions only active suspension can drive"
    s, g = query
    w = planner.spec.active_suspension_cost_weight
    ok_a, cost_a = active.evaluate(s, g)
    ok_b, cost_b = both.evaluate(s, g)
    assert ok_a and ok_b
    assert cost_b <= cost_a + 1e-9  # two modes pay the active weight only where needed
    assert cost_a > 0.9 * w * np.hypot(g[0] - s[0], g[1] - s[1])

    path = planner.plan(s, [g], time_s=2.0, modes=1, single_mode="active", stop_at_first=True, seed=0)
    assert path.status == "exact"
    assert path.poses and all(p.mode == Mode.ACTIVE for p in path.poses)
    x = np.array([p.pose.x for p in path.poses])
    y = np.array([p.pose.y for p in path.poses])
    yaw = np.array([p.pose.yaw for p in path.poses])
    assert planner.settler.settle(x, y, yaw).ok.all()
    with pytest.raises(InvalidInput, match="single_mode"):
        planner.plan(s, [g], time_s=1.0, modes=1, single_mode="both")
