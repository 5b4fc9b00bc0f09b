"""Start and goal checks: inside the map, settleable, with a helpful error when not.

A start or goal outside the map raises ``OutsideMap``. One that cannot settle raises
``GoalNotTraversable`` naming the reason and the nearest settleable point within
``search_radius_m`` (1 m) if there is one, else the nearest point where the rover stands in
the map's stand layer (``stand_layer``), on ground connected to the start when one is given.
When the plan's Planner holds the map's lattice graph, a goal's message names the nearest
point reachable from the start instead (``goal_reach``). A goal without a yaw gets the
settleable yaw closest to the direction of arrival. With keep-outs (``Settler.with_keep_outs``)
the message also names the keep-out a point lies in or next to.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from server.autonomy.errors import GoalNotTraversable, OutsideMap
from server.autonomy.keep_out_grid import settle_reach_m
from server.autonomy.mode_policy import ModePolicy
from server.autonomy.planner.goal_reach import Reachable
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.stand_layer import stand_layer_for
from server.autonomy.settle_types import MODE_ACTIVE, SettleReason
from server.autonomy.transforms import wrap_angle


def check_inside(validity: StateValidity, label: str, x: float, y: float) -> None:
    """Raise OutsideMap if (x, y) is outside the map's horizontal extent."""
    lk = validity.settler.lookup
    if not bool(lk.inside_xy(np.array([x]), np.array([y]))[0]):
        raise OutsideMap(
            f"{label} ({x:.2f}, {y:.2f}) is outside the map, which spans x "
            f"[{lk.bounds_min[0]:.2f}, {lk.bounds_max[0]:.2f}] and y "
            f"[{lk.bounds_min[1]:.2f}, {lk.bounds_max[1]:.2f}] m; give a point inside it"
        )


def _why(validity: StateValidity, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> str:
    res = validity.settler.settle(x, y, yaw)
    reasons = [SettleReason(int(r)).label for r in res.reason]
    if validity.policy is ModePolicy.PASSIVE_ONLY:
        reasons = [
            "active_suspension_needed (passive-only plan)" if r == "ok" and m == MODE_ACTIVE else r
            for r, m in zip(reasons, res.mode.tolist(), strict=True)
        ]
    uniq = sorted(set(reasons))
    return "/".join(uniq)


def nearest_settleable(
    validity: StateValidity, x: float, y: float, search_radius_m: float = 1.0, yaws: int = 8,
    band_m: float = 0.5,
) -> tuple[float, float, float] | None:
    """The nearest (x, y, yaw) within ``search_radius_m`` that settles, or None.

    Candidates lie on a 0.1 m grid around (x, y), each at ``yaws`` headings. They are settled
    in rings of ``band_m`` from the centre outwards, and the search stops at the first ring
    holding a valid pose: every closer candidate lay in an earlier ring, so the answer is the
    same as settling them all, at a fraction of the cost when a pose settles nearby (a 3 m
    search settles ~23 k poses in full). Ties keep the grid order.
    """
    step = 0.1
    g = np.arange(-search_radius_m, search_radius_m + 1e-9, step)
    gx, gy = np.meshgrid(g, g, indexing="ij")
    r = np.hypot(gx, gy).ravel()
    keep = r <= search_radius_m + 1e-9
    dx, dy, r = gx.ravel()[keep], gy.ravel()[keep], r[keep]
    a = np.linspace(-np.pi, np.pi, yaws, endpoint=False)
    band = np.floor(r / band_m).astype(int)
    for b in range(int(band.max()) + 1):
        sel = np.flatnonzero(band == b)
        if sel.size == 0:
            continue
        px = np.repeat(x + dx[sel], yaws)
        py = np.repeat(y + dy[sel], yaws)
        pa = np.tile(a, sel.size)
        ok = validity.verdicts(px, py, pa)
        if ok.any():
            dist = np.repeat(r[sel], yaws)
            i = int(np.flatnonzero(ok)[np.argmin(dist[ok])])
            return float(px[i]), float(py[i]), float(pa[i])
    return None


def settle_endpoint(
    validity: StateValidity,
    label: str,
    x: float,
    y: float,
    yaw: float | None,
    heading_hint: float,
    start_xy: tuple[float, float] | None = None,
    reach: Callable[[float, float], Reachable | None] | None = None,
) -> float:
    """Check an endpoint and return its yaw (the given one, or the best settleable one).

    ``start_xy``: where the rover starts; the hint for a goal that cannot settle then names
    standable ground connected to it. ``reach``: (x, y) -> the nearest point reachable from
    the start (``goal_reach.nearest_reachable`` on the map's lattice graph); when given, the
    hint names that point instead (a chain of valid motions joins it to the start).

    Raises:
        OutsideMap: (x, y) is outside the map.
        GoalNotTraversable: no allowed settle at (x, y) (at the given yaw, or at any yaw).
    """
    check_inside(validity, label, x, y)
    if yaw is not None:
        cands = np.array([float(yaw)])
    else:
        offsets = np.linspace(-np.pi, np.pi, 24, endpoint=False)
        order = np.argsort(np.abs(offsets))
        cands = np.asarray(wrap_angle(heading_hint + offsets[order]), dtype=float)
    xs = np.full(cands.size, float(x))
    ys = np.full(cands.size, float(y))
    ok = validity.verdicts(xs, ys, cands)
    if ok.any():
        return float(cands[int(np.flatnonzero(ok)[0])])
    why = _why(validity, xs, ys, cands)
    at = "at that yaw" if yaw is not None else "at any yaw"
    why += _keep_out_note(validity, x, y)
    if reach is not None:
        point = reach(x, y)
        hint = ("; " + point.describe()) if point is not None else \
            "; no point of the lattice grid is reachable from the start: the start is boxed in"
        raise GoalNotTraversable(f"{label} ({x:.2f}, {y:.2f}) cannot be settled {at}: {why}{hint}")
    near = nearest_settleable(validity, x, y)
    if near is not None and (start_xy is None or _connected(validity, near[:2], start_xy)):
        hint = f"; the nearest settleable pose within 1 m is ({near[0]:.2f}, {near[1]:.2f}, yaw {near[2]:.2f})"
    elif near is not None:
        hint = (f"; the nearest settleable pose within 1 m, ({near[0]:.2f}, {near[1]:.2f}), is on ground "
                f"not connected to the start" + _layer_hint(validity, x, y, start_xy))
    else:
        hint = "; no pose within 1 m settles either" + _layer_hint(validity, x, y, start_xy)
    raise GoalNotTraversable(f"{label} ({x:.2f}, {y:.2f}) cannot be settled {at}: {why}{hint}")


def _keep_out_note(validity: StateValidity, x: float, y: float) -> str:
    """The keep-outs (``Settler.with_keep_outs``) the point lies in or within the rover's reach of."""
    settler = validity.settler
    reach = settle_reach_m(settler)
    notes = []
    for k in settler.keep_outs:
        d = float(np.hypot(x - k.x, y - k.y))
        if d <= k.radius_m + reach:
            where = "inside" if d <= k.radius_m else f"{d - k.radius_m:.2f} m from the edge of"
            notes.append(f"{where} the keep-out at ({k.x:.2f}, {k.y:.2f}), radius {k.radius_m:.2f} m"
                         + (f", placed after a {k.kind}" if k.kind else ""))
    return "" if not notes else " (" + "; ".join(notes) + ")"


def _connected(validity: StateValidity, a: tuple[float, float], b: tuple[float, float]) -> bool:
    return stand_layer_for(validity.settler).connected(a, b, validity.policy)


def _layer_hint(validity: StateValidity, x: float, y: float, start_xy: tuple[float, float] | None) -> str:
    """Where the stand layer says the rover stands nearest to (x, y) (connected to the start)."""
    layer = stand_layer_for(validity.settler)
    near = layer.nearest_standable(x, y, validity.policy, connected_to=start_xy)
    if near is None:
        where = " connected to the start" if start_xy is not None else ""
        return f"; the map has no standable ground{where}, pick another place"
    pose = nearest_settleable(validity, near[0], near[1], search_radius_m=layer.cell_m)
    px, py = (pose[0], pose[1]) if pose is not None else near
    what = "reachable ground connected to the start" if start_xy is not None else "standable ground"
    return (f"; the nearest {what} is at ({px:.2f}, {py:.2f}), "
            f"{float(np.hypot(px - x, py - y)):.1f} m away")
