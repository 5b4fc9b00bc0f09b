"""Hazard classes of a site's TRUE terrain, per heightfield node, and per swept motion.

The conservatism report stratifies its samples by these classes and tabulates its confusion
matrices by them. They are measured from the simulator's truth (the site's heightfield, its
overhang slabs and fragile patches), never from the planner's map, so the planner is judged
against terrain it did not see as such. Node (i, j) of the heightfield is at
(i, j) * resolution in G; metres.

Classes, with the rule that marks a node (``HazardRules`` holds the numbers):

- ``overhang``: under or within ``overhang_margin_m`` of an overhang slab's polygon;
- ``fragile``: within a fragile crust patch (its radius plus a wheel radius);
- ``face``: the ground rises more than tan(``HazardRules.face_slope_deg``) times ``face_run_m``
  over ``face_run_m`` (the planner's face slope over its judging run);
- ``step``: a height jump of at least ``step_jump_m`` between neighbouring nodes (a vertical
  edge the 5 cm mesh holds: crust rims, plate edges, nodule flanks);
- ``nodule``: standing ``nodule_relief_m`` above the grey opening of the terrain over
  ``nodule_width_m`` (a bump narrower than that: nodules, pinnacles);
- ``flat``: none of the above.

A motion's class is the first of ``HAZARD_CLASSES`` that any node under the footprint box
swept along it holds (``MotionHazards.primary``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from server.autonomy.errors import InvalidInput
from server.autonomy.rover_spec import RoverSpec
from server.sim.site import Site

HAZARD_CLASSES: tuple[str, ...] = ("overhang", "fragile", "face", "step", "nodule", "flat")
"""The classes in priority order (a motion over several gets the first)."""


@dataclass(frozen=True)
class HazardRules:
    """The numbers of the node rules (module docstring); chosen, not fitted.

    Attributes:
        face_run_m: Run over which a face's slope is measured (m).
        face_slope_deg: A face is steeper than this (deg): the planner's
            ``RoverSpec.face_slope_deg`` before its calibration, kept fixed here so the
            classes of runs at different commits (and planner parameters) compare.
        face_min_rise_m: A face rises at least this over ``face_run_m`` as well (m).
        step_jump_m: Neighbour height jump that marks a step (m).
        nodule_relief_m: Height above the opened terrain that marks a nodule (m).
        nodule_width_m: Width of the opening (m), wider than the widest nodule.
        overhang_margin_m: Margin round an overhang slab's polygon (m): a wheel's diameter.
        swept_margin_m: Margin round the footprint box swept along a motion (m).
    """

    face_run_m: float = 0.15
    face_slope_deg: float = 35.0
    face_min_rise_m: float = 0.08
    step_jump_m: float = 0.05
    nodule_relief_m: float = 0.06
    nodule_width_m: float = 1.25
    overhang_margin_m: float = 0.25
    swept_margin_m: float = 0.10


@dataclass
class HazardMap:
    """Per-node hazard masks of one site ((nx, ny) bool each, ``HAZARD_CLASSES`` but flat)."""

    masks: dict[str, np.ndarray]
    resolution_m: float
    size_m: float

    @property
    def shape(self) -> tuple[int, int]:
        m = next(iter(self.masks.values()))
        return int(m.shape[0]), int(m.shape[1])

    def flat_mask(self) -> np.ndarray:
        """Nodes of no hazard class."""
        any_hazard = np.zeros(self.shape, dtype=bool)
        for m in self.masks.values():
            any_hazard |= m
        return ~any_hazard

    def mask(self, name: str) -> np.ndarray:
        if name == "flat":
            return self.flat_mask()
        if name not in self.masks:
            raise InvalidInput(f"unknown hazard class {name!r}: use one of {HAZARD_CLASSES}")
        return self.masks[name]

    def fractions(self) -> dict[str, float]:
        """Fraction of the site's nodes in each class (a node may be in several)."""
        return {c: round(float(self.mask(c).mean()), 5) for c in HAZARD_CLASSES}


def _polygon_mask(poly: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """(len(xs), len(ys)) even-odd inside test of the grid nodes against a polygon (K, 2)."""
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = np.zeros(gx.shape, dtype=bool)
    k = len(poly)
    for a in range(k):
        (x0, y0), (x1, y1) = poly[a], poly[(a + 1) % k]
        crosses = (y0 > gy) != (y1 > gy)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = x0 + (gy - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (gx < x_at)
    return inside


def slab_polygons(site: Site) -> list[np.ndarray]:
    """The (K, 2) xy polygons (G, m) of the site's overhang slabs (``stats["slabs"]``)."""
    slabs = site.stats.get("slabs") or []
    return [np.asarray(s["polygon_xy_m"], dtype=float) for s in slabs]  # type: ignore[attr-defined,index]


def hazard_map(site: Site, spec: RoverSpec, rules: HazardRules | None = None) -> HazardMap:
    """The hazard masks of ``site`` from its heightfield, slabs and fragile patches.

    Raises:
        InvalidInput: The site has no heightfield (a loaded mesh): there is no truth grid.
    """
    rules = rules or HazardRules()
    h = site.heightfield_m
    if h is None:
        raise InvalidInput("the conservatism report needs a generated site (its heightfield is the "
                           "truth the hazards are measured on); a loaded mesh has none")
    res = float(site.resolution_m)
    h = np.asarray(h, dtype=float)
    xs, ys = np.arange(h.shape[0]) * res, np.arange(h.shape[1]) * res
    jump = np.zeros(h.shape)
    for axis in (0, 1):
        d = np.abs(np.diff(h, axis=axis))
        sl_lo = [slice(None)] * 2
        sl_hi = [slice(None)] * 2
        sl_lo[axis], sl_hi[axis] = slice(0, -1), slice(1, None)
        jump[tuple(sl_lo)] = np.maximum(jump[tuple(sl_lo)], d)
        jump[tuple(sl_hi)] = np.maximum(jump[tuple(sl_hi)], d)
    run = max(1, int(round(rules.face_run_m / res)))
    rise_cap = max(rules.face_min_rise_m, math.tan(math.radians(rules.face_slope_deg)) * run * res)
    # Largest height range within a (run+1)-node window: a rise over the run, either way.
    size = run + 1
    rise = ndimage.maximum_filter(h, size=size) - ndimage.minimum_filter(h, size=size)
    face = rise > rise_cap
    step = (jump >= rules.step_jump_m) & ~face
    width = max(3, int(round(rules.nodule_width_m / res)) | 1)
    relief = h - ndimage.grey_opening(h, size=(width, width))
    nodule = relief >= rules.nodule_relief_m
    overhang = np.zeros(h.shape, dtype=bool)
    for poly in slab_polygons(site):
        overhang |= _polygon_mask(poly, xs, ys)
    if overhang.any():
        grow = max(1, int(round(rules.overhang_margin_m / res)))
        overhang = ndimage.binary_dilation(overhang, iterations=grow)
    fragile = np.zeros(h.shape, dtype=bool)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    for fp in site.fragile:
        fragile |= np.hypot(gx - fp.x, gy - fp.y) <= fp.radius_m + spec.wheel_radius_m
    return HazardMap({"overhang": overhang, "fragile": fragile, "face": face, "step": step,
                      "nodule": nodule}, res, float(site.size_m))


@dataclass(frozen=True)
class MotionHazards:
    """The hazard classes under a motion's swept footprint: ``flags`` per class, ``primary``."""

    flags: dict[str, bool]

    @property
    def primary(self) -> str:
        for c in HAZARD_CLASSES[:-1]:
            if self.flags.get(c, False):
                return c
        return "flat"


def swept_nodes(hmap: HazardMap, spec: RoverSpec, start_xy: tuple[float, float], end_xy: tuple[float, float],
                rules: HazardRules | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Node indices (i, j) under the footprint box (wheels included) swept from start to end."""
    rules = rules or HazardRules()
    p0, p1 = np.asarray(start_xy, dtype=float), np.asarray(end_xy, dtype=float)
    length = float(np.linalg.norm(p1 - p0))
    u = (p1 - p0) / length if length > 1e-9 else np.array([1.0, 0.0])
    n = np.array([-u[1], u[0]])
    fp = spec.footprint_array
    half_len = float(np.abs(fp[:, 0]).max()) + spec.wheel_radius_m + rules.swept_margin_m
    half_wid = float(np.abs(fp[:, 1]).max()) + spec.wheel_width_m / 2 + rules.swept_margin_m
    res = hmap.resolution_m
    a = np.arange(-half_len, length + half_len + 1e-9, res / 2)
    b = np.arange(-half_wid, half_wid + 1e-9, res / 2)
    ga, gb = np.meshgrid(a, b, indexing="ij")
    pts = p0 + ga.reshape(-1, 1) * u + gb.reshape(-1, 1) * n
    ij = np.rint(pts / res).astype(int)
    nx, ny = hmap.shape
    ok = (ij[:, 0] >= 0) & (ij[:, 0] < nx) & (ij[:, 1] >= 0) & (ij[:, 1] < ny)
    ij = np.unique(ij[ok], axis=0)
    return ij[:, 0], ij[:, 1]


def motion_hazards(hmap: HazardMap, spec: RoverSpec, start_xy: tuple[float, float],
                   end_xy: tuple[float, float], rules: HazardRules | None = None) -> MotionHazards:
    """The classes any node under the motion's swept footprint holds."""
    i, j = swept_nodes(hmap, spec, start_xy, end_xy, rules)
    flags = {c: bool(m[i, j].any()) for c, m in hmap.masks.items()}
    flags["flat"] = not any(flags.values())
    return MotionHazards(flags)
