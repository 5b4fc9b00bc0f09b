"""Bad goals on a real survey map (site 3, 16 m): each reason is named with a reachable point.

A goal on unobserved ground, on ground the rover cannot stand on, or inside a keep-out raises
``GoalNotTraversable`` naming the reason and the nearest point reachable from the start (on the
map's lattice graph, which the Planner holds: ``map_layers.hold_map_graph``), within a second
of CPU. The named point is then planned to from the same start: it is reachable.
"""

from __future__ import annotations

import re
import time
from typing import Any

import numpy as np
import pytest

from server.autonomy.errors import GoalNotTraversable
from server.autonomy.planner import Planner
from server.autonomy.planner.map_layers import hold_map_graph
from server.autonomy.recovery import KeepOut
from server.autonomy.settle_types import SettleReason
from server.autonomy.transforms import wrap_angle

POINT = re.compile(r"nearest reachable point is \((-?[\d.]+), (-?[\d.]+), yaw (-?[\d.]+)\)")


@pytest.fixture(scope="module")
def site3() -> tuple[Planner, tuple[float, float, float]]:
    from server.sim.site_map import load_or_build_site_map
    from server.sim.sites import generate_site

    site = generate_site(3, seed=0, size_m=16.0)  # ridges: unobserved lee sides, steep faces
    assert site.mission is not None
    planner = Planner(load_or_build_site_map(3, seed=0, size_m=16.0))
    hold_map_graph(planner)
    return planner, tuple(float(v) for v in site.mission.start)  # type: ignore[return-value]


def _cell_where(planner: Planner, start: tuple[float, float, float], every_yaw: Any) -> tuple[float, float]:
    """The point of a 0.5 m grid nearest the start (beyond 2 m, inside the map's margin) whose
    settles at the goal check's 24 headings (``settle_endpoint``: from the direction of arrival
    from the start) satisfy ``every_yaw`` (reason codes (24,) -> bool)."""
    g = np.arange(1.0, 15.01, 0.5)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    offsets = np.linspace(-np.pi, np.pi, 24, endpoint=False)
    offsets = offsets[np.argsort(np.abs(offsets))]
    hint = np.arctan2(gy - start[1], gx - start[0])
    yaws = np.asarray(wrap_angle((hint[:, None] + offsets[None, :]).ravel()), dtype=float)
    res = planner.settler.settle(np.repeat(gx, 24), np.repeat(gy, 24), yaws)
    hit = np.array([bool(every_yaw(r)) for r in res.reason.reshape(-1, 24)])
    d = np.hypot(gx - start[0], gy - start[1])
    sel = hit & (d > 2.0)
    assert sel.any()
    k = int(np.flatnonzero(sel)[np.argmin(d[sel])])
    return float(gx[k]), float(gy[k])


def _refused(planner: Planner, start: tuple[float, float, float], goal: tuple[float, float],
             keep_outs: tuple[KeepOut, ...] = ()) -> tuple[str, tuple[float, float, float]]:
    c0 = time.process_time()
    with pytest.raises(GoalNotTraversable) as err:
        planner.plan(start, [goal], time_s=5.0, max_motions=1000, stop_at_first=True,
                     lattice_fallback=True, keep_outs=keep_outs)
    assert time.process_time() - c0 < 1.0  # the "in under 1 s" (CPU: the machine is shared)
    text = str(err.value)
    m = POINT.search(text)
    assert m is not None, text
    return text, (float(m.group(1)), float(m.group(2)), float(m.group(3)))


def _reachable(planner: Planner, start: tuple[float, float, float], point: tuple[float, float, float],
               keep_outs: tuple[KeepOut, ...] = ()) -> None:
    path = planner.plan(start, [point], time_s=5.0, max_motions=1000, stop_at_first=True,
                        lattice_first=True, keep_outs=keep_outs)
    assert path.status == "exact", path.reason


def test_a_goal_on_unobserved_ground(site3: tuple[Planner, tuple[float, float, float]]) -> None:
    planner, start = site3
    goal = _cell_where(planner, start, lambda r: (r == SettleReason.UNOBSERVED).all())
    text, point = _refused(planner, start, goal)
    assert "cannot be settled at any yaw: unobserved" in text
    _reachable(planner, start, point)


def test_a_goal_on_ground_the_rover_cannot_stand_on(site3: tuple[Planner, tuple[float, float, float]]) -> None:
    planner, start = site3
    bad = (SettleReason.LIMB_SATURATION, SettleReason.BODY_COLLISION, SettleReason.TOO_STEEP,
           SettleReason.OVERHANG)
    goal = _cell_where(planner, start, lambda r: np.isin(r, bad).all())
    text, point = _refused(planner, start, goal)
    reasons = text.split("cannot be settled at any yaw: ")[1].split(";")[0].split(" (")[0].split("/")
    assert reasons and set(reasons) <= {SettleReason(int(b)).label for b in bad}, text
    _reachable(planner, start, point)


def test_a_goal_inside_a_keep_out(site3: tuple[Planner, tuple[float, float, float]]) -> None:
    planner, start = site3
    # A goal on open ground that plans without the keep-out, then a pillar placed on it.
    goal = _cell_where(planner, start, lambda r: (r == SettleReason.OK).all())
    assert planner.plan(start, [goal], time_s=5.0, max_motions=1000, stop_at_first=True,
                        lattice_fallback=True).status == "exact"
    ko = (KeepOut(goal[0], goal[1], 0.6, 10.0, "hub_snag"),)
    text, point = _refused(planner, start, goal, ko)
    assert f"inside the keep-out at ({goal[0]:.2f}, {goal[1]:.2f}), radius 0.60 m, placed after a hub_snag" in text
    assert np.hypot(point[0] - goal[0], point[1] - goal[1]) > 0.6  # outside the pillar
    _reachable(planner, start, point, ko)


def test_without_the_stored_graph_the_hint_is_the_stand_layers(
        site3: tuple[Planner, tuple[float, float, float]]) -> None:
    held, start = site3
    planner = Planner(held.map)  # holds no graph: the goal check never builds one
    goal = _cell_where(planner, start, lambda r: (r == SettleReason.UNOBSERVED).all())
    with pytest.raises(GoalNotTraversable) as err:
        planner.plan(start, [goal], time_s=5.0, max_motions=1000)
    assert "nearest reachable point" not in str(err.value)
    assert planner.lattice_graphs.built == 0 and planner.lattice_graphs.loaded == 0
