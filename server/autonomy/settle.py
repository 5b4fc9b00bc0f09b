"""Batched rover settling on a TerrainMap (paper II-C, "The rover settling procedure").

For N poses (x, y, yaw) in the map frame G:

1. The footprint (``RoverSpec.footprint_m``, in R) is rotated by yaw about gravity and each
   wheel, a sphere of the wheel radius, starts just above the highest occupied voxel under
   it. Wheels are lowered by sphere tracing: each step moves down by the ESDF distance
   minus the wheel radius (never a fixed increment) until contact. A wheel whose contact
   has no observed (OCCUPIED) surface voxel at or near it is a failed settle (unobserved).
2. Roll and pitch come from a least-squares plane through the four contacts.
3. The safe chassis-height window: start where the limb with the highest contact is at
   its retraction limit; raise the chassis box (covered by spheres, checked against the
   ESDF) until collision-free: the minimum height. If the lowest contact is then beyond
   the extension limit the settle fails. Keep raising until the extension limit or an
   obstacle above: the maximum height.
4. The mode is active when the contact-height spread exceeds
   ``RoverSpec.active_suspension_threshold_m``.

Everything is vectorised over poses; only the still-unresolved subset is queried per step.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from server.autonomy.errors import InvalidInput
from server.autonomy.keep_out_grid import keep_out_params
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.sdf_lookup import OCCUPIED_STATE, SdfLookup, patched_column_grids
from server.autonomy.settle_kernel import KernelTables, build_tables, settle_batch
from server.autonomy.settle_types import (
    MODE_ACTIVE,
    MODE_PASSIVE,
    SettleReason,
    SettleResult,
)
from server.autonomy.transforms import rpy_to_matrix


@dataclass(frozen=True)
class SettleConfig:
    """Numerical settings of settling (not rover numbers; those are in RoverSpec).

    Attributes:
        contact_tol_m: A wheel is in contact when ESDF distance - radius <= this (m).
        min_step_m: Smallest sphere-trace step (m), so grazing walls cannot stall a trace.
        max_trace_steps: Sphere-trace iterations before a wheel is declared lost.
        body_cell_m: Target cell size of the chassis-box sphere cover (m).
        max_body_steps: Raising iterations when looking for a collision-free chassis.
        body_min_step_m: Smallest raise (m) of a colliding chassis per iteration.
        upper_step_m: Step (m) when searching for an obstacle above the chassis.
        ground_seen_radius_vox: Half-width (voxels) of the block around a wheel contact in
            which one OCCUPIED voxel counts the ground there as observed. 2 suits survey
            maps; a local LiDAR map leaves gaps between the beam rings that grow with range
            (~0.25 m at 4 m for 32 rings), so local-only planning uses more.
    """

    contact_tol_m: float = 0.002
    min_step_m: float = 0.002
    max_trace_steps: int = 60
    body_cell_m: float = 0.15
    max_body_steps: int = 12
    body_min_step_m: float = 0.01
    upper_step_m: float = 0.05
    ground_seen_radius_vox: int = 2


def body_sphere_cover(spec: RoverSpec, cell_m: float) -> tuple[np.ndarray, float]:
    """Sphere centres (M, 3) in R and one radius (m) whose union covers the chassis box.

    The box is split into a grid of cells on its mid-plane (full height); each cell's
    circumscribed sphere is used, so an ESDF clearance above the radius at every centre
    proves the whole box free.
    """
    sx, sy, sz = spec.chassis_size_m
    nx = max(1, int(np.ceil(sx / cell_m)))
    ny = max(1, int(np.ceil(sy / cell_m)))
    cx = (np.arange(nx) + 0.5) * (sx / nx) - sx / 2
    cy = (np.arange(ny) + 0.5) * (sy / ny) - sy / 2
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    centres = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    radius = float(np.sqrt((sx / nx / 2) ** 2 + (sy / ny / 2) ** 2 + (sz / 2) ** 2))
    return centres, radius


class Settler:
    """Settles batches of poses on one map. Build once per map; ``settle`` is re-entrant.

    Args:
        terrain_map: The TerrainMap to settle on.
        spec: Rover numbers.
        config: Numerical settings.
    """

    def __init__(self, terrain_map: Any, spec: RoverSpec, config: SettleConfig | None = None) -> None:
        self.map = terrain_map
        self.spec = spec
        self.config = config or SettleConfig()
        self.lookup = SdfLookup(terrain_map, top_filter_radius_m=spec.wheel_radius_m)
        self.footprint = spec.footprint_array  # (4, 2) in R
        self.body_centres, self.body_radius = body_sphere_cover(spec, self.config.body_cell_m)
        self.coarse_centres, self.coarse_radius = body_sphere_cover(spec, spec.chassis_size_m[0] / 2)
        u = self.footprint[:, 0] - self.footprint[:, 0].mean()
        v = self.footprint[:, 1] - self.footprint[:, 1].mean()
        self._u = u
        self._v = v
        self._u2 = float((u * u).sum())
        self._v2 = float((v * v).sum())
        self.settles = 0
        self._tables: KernelTables | None = None
        self.keep_outs: tuple[Any, ...] = ()
        self._base: Settler | None = None

    @property
    def tables(self) -> KernelTables:
        """This map's grids and numbers for the compiled settle (built on first use)."""
        if self._tables is None:
            self._tables = build_tables(self)
        return self._tables

    @property
    def base(self) -> Settler:
        """The Settler on the map without keep-outs (itself unless ``with_keep_outs`` made it)."""
        return self if self._base is None else self._base

    def with_keep_outs(self, keep_outs: Sequence[Any]) -> Settler:
        """A Settler on this map plus keep-out pillars (``recovery.KeepOut``), sharing its grids.

        The compiled settle and every kernel reading ``tables`` (the motion checker) see each
        pillar exactly as ``recovery.apply_keep_outs`` writes it into a copy of the map
        (``keep_out_grid``: the pillars ride in the kernel's parameter vector, the two column
        grids are patched copies), at the cost of a few small arrays instead of a map copy and a
        new lookup. The numpy reference (``settle_reference``, ``lookup``) reads the map without
        them. The keep-outs replace any this Settler has; none gives the base Settler.

        Raises:
            InvalidInput: a keep-out without finite x, y, top or a positive radius.
        """
        base = self.base
        if not keep_outs:
            return base
        lk = base.lookup
        rest, under = patched_column_grids(lk, keep_outs)
        t = base.tables
        p = keep_out_params(t.p, keep_outs, lk.origin, lk.resolution_m, lk.truncation_m, lk.shape[:2])
        out = copy.copy(base)
        out._base, out.keep_outs, out.settles = base, tuple(keep_outs), 0
        out._tables = replace(t, rest=np.ascontiguousarray(rest, dtype=float),
                              undercut=np.ascontiguousarray(under, dtype=np.bool_), p=p)
        return out

    # -- step 1: wheels -------------------------------------------------------------
    def _trace_wheels(self, wx: np.ndarray, wy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sphere-trace wheels at (M,) xy to contact. Returns (centre z, found).

        Each wheel starts at its precomputed resting-height estimate and moves vertically by
        the ESDF gap (distance - wheel radius): down while free, up while penetrating, until
        |gap| <= ``contact_tol_m``. On a slope the gap shrinks by less than the step; the
        measured ratio (secant of gap against height) scales the next step, so traces
        converge in a few iterations instead of creeping down the slope.
        """
        cfg = self.config
        r = self.spec.wheel_radius_m
        lk = self.lookup
        z = lk.rest_z(wx, wy)
        found = np.zeros(wx.shape, dtype=bool)
        floor_z = lk.bounds_min[2]
        idx = np.flatnonzero(~np.isnan(z))
        prev_gap = np.full(wx.shape, np.nan)
        prev_z = np.full(wx.shape, np.nan)
        for _ in range(cfg.max_trace_steps):
            if idx.size == 0:
                break
            zi = z[idx]
            gap = lk.distance(np.stack([wx[idx], wy[idx], zi], axis=1)) - r
            hit = np.abs(gap) <= cfg.contact_tol_m
            found[idx[hit]] = True
            dz = zi - prev_z[idx]
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = (gap - prev_gap[idx]) / dz
            ratio = np.where(np.isfinite(ratio), np.clip(ratio, 0.25, 1.0), 1.0)
            step = gap / ratio
            step = np.where(gap > 0, np.maximum(step, cfg.min_step_m), step)
            prev_gap[idx], prev_z[idx] = gap, zi
            z[idx] = zi - np.where(hit, 0.0, step)
            idx = idx[~hit & (z[idx] > floor_z)]
        return z, found

    # -- steps 2-4 --------------------------------------------------------------------
    def settle(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> SettleResult:
        """Settle N poses (x, y in G in m, yaw about gravity in rad), compiled (``settle_kernel``).

        The same procedure and numbers as ``settle_reference`` (equal to rounding), pose by
        pose in compiled loops: fast for small batches too.
        """
        x, y, yaw = _poses(x, y, yaw)
        n = x.shape[0]
        self.settles += n
        reason = np.empty(n, dtype=np.int8)
        world = np.zeros((n, 4, 4))
        centres = np.empty((n, 4, 3))
        h_min, h_max, spread = np.empty(n), np.empty(n), np.empty(n)
        mode = np.empty(n, dtype=np.int8)
        settle_batch(*self.tables.args(), np.ascontiguousarray(x), np.ascontiguousarray(y),
                     np.ascontiguousarray(yaw), reason, world, centres, h_min, h_max, mode, spread)
        contacts = centres - np.array([0.0, 0.0, self.spec.wheel_radius_m])
        return SettleResult(
            ok=reason == SettleReason.OK, reason=reason, world_from_rover=world, contacts_world=contacts,
            body_z_min_m=h_min, body_z_max_m=h_max, mode=mode, contact_spread_m=spread,
            wheel_centres_world=centres,
        )

    def settle_reference(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> SettleResult:
        """Settle N poses with numpy over the batch: the reference ``settle`` is checked against."""
        x, y, yaw = _poses(x, y, yaw)
        n = x.shape[0]
        self.settles += n
        spec, lk = self.spec, self.lookup
        r = spec.wheel_radius_m
        reason = np.full(n, SettleReason.OK, dtype=np.int8)

        c, s = np.cos(yaw), np.sin(yaw)
        fx, fy = self.footprint[:, 0], self.footprint[:, 1]
        wx = x[:, None] + c[:, None] * fx - s[:, None] * fy  # (N, 4)
        wy = y[:, None] + s[:, None] * fx + c[:, None] * fy
        inside = lk.inside_xy(wx, wy).all(axis=1) & lk.inside_xy(x, y)
        reason[~inside] = SettleReason.OUTSIDE_MAP

        centres = np.full((n, 4, 3), np.nan)
        centres[..., 0], centres[..., 1] = wx, wy
        todo = np.flatnonzero(inside)
        zc, found = self._trace_wheels(wx[todo].ravel(), wy[todo].ravel())
        zc = zc.reshape(-1, 4)
        found = found.reshape(-1, 4)
        centres[todo, :, 2] = zc
        cpts = centres[todo]
        seen = self._ground_seen(cpts - np.array([0.0, 0.0, r]))
        wheel_ok = (found & seen).all(axis=1)
        reason[todo[~wheel_ok]] = SettleReason.UNOBSERVED
        contacts = centres - np.array([0.0, 0.0, r])

        # Plane fit in the yaw frame: z = a + sx*u + sy*v (u forward, v left).
        zc_all = contacts[..., 2]
        slope_x = (zc_all * self._u).sum(axis=1) / self._u2
        slope_y = (zc_all * self._v).sum(axis=1) / self._v2
        pitch = -np.arctan(slope_x)
        roll = np.arctan(slope_y / np.sqrt(1.0 + slope_x**2))
        cos_tilt = 1.0 / np.sqrt(1.0 + slope_x**2 + slope_y**2)
        rot = rpy_to_matrix(roll, pitch, yaw)  # (N, 3, 3) world_from_rover
        # Contact z in R at body height h: a_i - h * R22, a_i = (R^T (c_i - (x, y, 0)))_z.
        rel = contacts - np.stack([x, y, np.zeros(n)], axis=1)[:, None, :]
        a = np.einsum("nj,nij->ni", rot[:, :, 2], rel)
        r22 = rot[:, 2, 2]
        h_start = (a.max(axis=1) - spec.contact_z_min_retraction_m) / r22
        h_ext = (a.min(axis=1) - spec.contact_z_max_extension_m) / r22
        sat = (reason == SettleReason.OK) & (h_start > h_ext)
        reason[sat] = SettleReason.LIMB_SATURATION
        steep = (reason == SettleReason.OK) & (cos_tilt < np.cos(spec.planning_max_tilt_rad))
        reason[steep] = SettleReason.TOO_STEEP


        h_min = np.full(n, np.nan)
        h_max = np.full(n, np.nan)
        live = np.flatnonzero(reason == SettleReason.OK)
        if live.size:
            hmin_l, ok_l = self._raise_until_free(x[live], y[live], rot[live], h_start[live], h_ext[live])
            reason[live[~ok_l]] = SettleReason.BODY_COLLISION
            good = live[ok_l]
            h_min[good] = hmin_l[ok_l]
            h_max[good] = self._upper_limit(x[good], y[good], rot[good], h_min[good], h_ext[good])

        ok = reason == SettleReason.OK
        h_nom = (a.mean(axis=1) - spec.contact_z_nominal_m) / r22
        body_z = np.where(ok, np.clip(h_nom, h_min, h_max), h_nom)
        world_from_rover = np.zeros((n, 4, 4))
        world_from_rover[:, :3, :3] = rot
        world_from_rover[:, 0, 3], world_from_rover[:, 1, 3], world_from_rover[:, 2, 3] = x, y, body_z
        world_from_rover[:, 3, 3] = 1.0
        spread = zc_all.max(axis=1) - zc_all.min(axis=1)
        mode = np.where(spread > spec.active_suspension_threshold_m, MODE_ACTIVE, MODE_PASSIVE)
        return SettleResult(
            ok=ok, reason=reason, world_from_rover=world_from_rover, contacts_world=contacts,
            body_z_min_m=h_min, body_z_max_m=h_max, mode=mode.astype(np.int8),
            contact_spread_m=spread, wheel_centres_world=centres,
        )

    def _ground_seen(self, contacts: np.ndarray) -> np.ndarray:
        """(..., ) True where the ground at a wheel contact was observed.

        Ray-integrated maps (survey, SLAM) hold a one-voxel OCCUPIED shell where rays hit,
        over an UNOBSERVED interior, and grazing rays can leave the free voxels just above a
        slope unobserved. The ground is seen when the voxel at the contact or one voxel below
        it is OCCUPIED (every fully observed map), else when any voxel of the 5x5x5 block
        around the contact (+-2 voxels) is: the scanned shell beside a contact on a slope, or
        under a thin unobserved layer that grazing rays left above the ground.
        """
        lk = self.lookup
        res = lk.resolution_m
        seen = (lk.state(contacts) == OCCUPIED_STATE) | (
            lk.state(contacts - np.array([0.0, 0.0, res])) == OCCUPIED_STATE)
        rest = np.flatnonzero(~seen.reshape(-1))
        if rest.size:
            seen.reshape(-1)[rest] = lk.occupied_near(contacts.reshape(-1, 3)[rest],
                                                      radius_vox=self.config.ground_seen_radius_vox)
        return seen

    def body_clearance(self, x: np.ndarray, y: np.ndarray, rot: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Smallest ESDF clearance (m) of the chassis sphere cover at body heights h; < 0 collides.

        Two coarse spheres (front and rear halves of the box) are tried first; only poses
        where they are not clear are checked with the fine cover. The value returned is a
        lower bound of the fine clearance where the coarse spheres are clear.
        """
        offset = np.stack([x, y, h], axis=1)[:, None, :]
        rt = np.transpose(rot, (0, 2, 1))
        coarse = np.matmul(self.coarse_centres[None], rt) + offset
        clear = (self.lookup.distance(coarse) - self.coarse_radius).min(axis=1)
        fine = np.flatnonzero(clear < 0.0)
        if fine.size:
            pts = np.matmul(self.body_centres[None], rt[fine]) + offset[fine]
            clear[fine] = (self.lookup.distance(pts) - self.body_radius).min(axis=1)
        return clear

    def _raise_until_free(
        self, x: np.ndarray, y: np.ndarray, rot: np.ndarray, h0: np.ndarray, h_ext: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Raise each chassis from h0 until free (step = penetration depth). (h_min, ok)."""
        h = h0.copy()
        free = np.zeros(h.shape, dtype=bool)
        idx = np.arange(h.size)
        for _ in range(self.config.max_body_steps):
            clear = self.body_clearance(x[idx], y[idx], rot[idx], h[idx])
            now_free = clear >= 0.0
            free[idx[now_free]] = True
            h[idx] += np.where(now_free, 0.0, np.maximum(-clear, self.config.body_min_step_m))
            idx = idx[~now_free & (h[idx] <= h_ext[idx])]
            if idx.size == 0:
                break
        return h, free & (h <= h_ext)

    def _upper_limit(
        self, x: np.ndarray, y: np.ndarray, rot: np.ndarray, h_min: np.ndarray, h_ext: np.ndarray
    ) -> np.ndarray:
        """Highest safe body height: h_ext unless an obstacle above stops the chassis first."""
        h_max = h_ext.copy()
        blocked = np.flatnonzero(self.body_clearance(x, y, rot, h_ext) < 0.0)
        if blocked.size == 0:
            return h_max
        h = h_min[blocked].copy()
        done = np.zeros(blocked.size, dtype=bool)
        step = self.config.upper_step_m
        while not done.all():
            nxt = np.minimum(h + step, h_ext[blocked])
            clear = self.body_clearance(x[blocked], y[blocked], rot[blocked], nxt)
            stop = ~done & ((clear < 0.0) | (nxt >= h_ext[blocked]))
            h = np.where(~done & (clear >= 0.0), nxt, h)
            done |= stop
        h_max[blocked] = h
        return h_max


def _poses(x: Any, y: Any, yaw: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N,) float arrays of x, y, yaw, broadcast; InvalidInput unless all finite."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    yaw = np.atleast_1d(np.asarray(yaw, dtype=float))
    x, y, yaw = np.broadcast_arrays(x, y, yaw)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(yaw))):
        raise InvalidInput("settle: x, y and yaw must be finite numbers")
    if x.ndim != 1:
        raise InvalidInput(f"settle: x, y and yaw must be scalars or 1-D arrays, got shape {x.shape}")
    return x, y, yaw


def settle(terrain_map: Any, spec: RoverSpec, x: Any, y: Any, yaw: Any) -> SettleResult:
    """Settle N poses on ``terrain_map`` (convenience: builds a Settler each call).

    Planners and benchmarks should build one ``Settler`` per map and reuse it.
    """
    return Settler(terrain_map, spec).settle(np.asarray(x), np.asarray(y), np.asarray(yaw))
