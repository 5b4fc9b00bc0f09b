"""The site mesh as static pybullet bodies, with breakable fragile-crust patches.

An in-memory pybullet mesh shape holds at most 131,072 vertices, so the mesh is cut into
tiles by triangle centroid (any triangle soup works, overhang caps included) and each tile
is a static concave triangle mesh (``GEOM_FORCE_CONCAVE_TRIMESH``). The triangles over a
fragile patch (paper V, Fig. 6b) form a separate "lid" body; beneath it sits a pit (the lid
lowered by the patch depth, walled round). When the vertical load a wheel puts on a lid
exceeds its ``break_load_n`` the lid is removed and the wheel drops into the pit.
Frame: world G, z up, metres, newtons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from server.autonomy.errors import InvalidInput
from server.sim.site import FragilePatch, Site

MAX_TILE_VERTICES = 100_000
"""Below pybullet's 131,072-vertex limit for an in-memory mesh shape."""
PIT_WALL_SEGMENTS = 24
NEAR_PATCH_M = 2.5
"""Only lids within this distance of the rover are checked for breaking."""


@dataclass
class CollapseEvent:
    """A fragile patch broke (simulator truth, for metrics and tests)."""

    t_s: float
    patch_index: int
    x: float
    y: float
    load_n: float


def _mesh_body(client: int, vertices: np.ndarray, triangles: np.ndarray, friction: float) -> int:
    shape = p.createCollisionShape(
        p.GEOM_MESH,
        vertices=vertices.tolist(),
        indices=triangles.reshape(-1).astype(int).tolist(),
        flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
        physicsClientId=client,
    )
    body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.0, physicsClientId=client)
    return int(body)


def _compact(vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keep only the vertices the triangles use; re-index."""
    used, inverse = np.unique(triangles.reshape(-1), return_inverse=True)
    return vertices[used], inverse.reshape(-1, 3).astype(np.int64)


def tile_triangles(vertices: np.ndarray, triangles: np.ndarray,
                   max_vertices: int = MAX_TILE_VERTICES) -> list[np.ndarray]:
    """Split triangle indices into xy tiles by centroid, each using <= max_vertices vertices.

    Returns:
        List of index arrays into ``triangles`` (one per non-empty tile).
    """
    if len(triangles) == 0:
        return []
    cent = vertices[triangles].mean(axis=1)
    lo = cent[:, :2].min(axis=0)
    span = np.maximum(cent[:, :2].max(axis=0) - lo, 1e-6)
    k = max(1, math.ceil(math.sqrt(1.3 * len(vertices) / max_vertices)))
    while True:
        cell = np.minimum((((cent[:, :2] - lo) / span) * k).astype(int), k - 1)
        key = cell[:, 0] * k + cell[:, 1]
        order = np.argsort(key, kind="stable")
        bounds = np.searchsorted(key[order], np.arange(k * k + 1))
        tiles = [order[bounds[c]:bounds[c + 1]] for c in range(k * k) if bounds[c + 1] > bounds[c]]
        if all(len(np.unique(triangles[t])) <= max_vertices for t in tiles):
            return tiles
        k *= 2


class TerrainBody:
    """Static terrain of one site inside a pybullet client.

    Args:
        client: pybullet physics client id.
        site: The site (mesh in G, fragile patches).
        friction: Terrain Coulomb friction coefficient.
    """

    def __init__(self, client: int, site: Site, friction: float) -> None:
        verts = np.asarray(site.vertices, dtype=float)
        tris = np.asarray(site.triangles, dtype=np.int64)
        if verts.ndim != 2 or verts.shape[1] != 3 or tris.ndim != 2 or tris.shape[1] != 3:
            raise InvalidInput("site mesh must be vertices (V, 3) and triangles (T, 3)")
        if len(tris) == 0:
            raise InvalidInput("site mesh has no triangles; generate the site first")
        self.client = client
        self.patches: tuple[FragilePatch, ...] = tuple(site.fragile)
        cent = verts[tris].mean(axis=1)
        on_patch = np.full(len(tris), -1)
        for k, fp in enumerate(self.patches):
            inside = np.hypot(cent[:, 0] - fp.x, cent[:, 1] - fp.y) <= fp.radius_m
            on_patch[inside & (on_patch < 0)] = k
        ground = tris[on_patch < 0]
        self.tile_ids: list[int] = []
        for idx in tile_triangles(verts, ground):
            v, t = _compact(verts, ground[idx])
            self.tile_ids.append(_mesh_body(client, v, t, friction))
        self.lid_ids: list[int | None] = []
        self.pit_ids: list[int] = []
        for k, fp in enumerate(self.patches):
            lid_tris = tris[on_patch == k]
            if len(lid_tris) == 0:
                raise InvalidInput(f"fragile patch {k} at ({fp.x}, {fp.y}) covers no triangle; "
                                   "give it a radius larger than the mesh resolution")
            v, t = _compact(verts, lid_tris)
            self.lid_ids.append(_mesh_body(client, v, t, friction))
            pv, pt = _pit_mesh(v, t, fp)
            self.pit_ids.append(_mesh_body(client, pv, pt, friction))
        self.collapses: list[CollapseEvent] = []

    @property
    def body_ids(self) -> list[int]:
        """Every terrain body currently in the world (tiles, intact lids, pits)."""
        return self.tile_ids + [b for b in self.lid_ids if b is not None] + self.pit_ids

    def check_breaks(self, rover_id: int, rover_xy: np.ndarray, t_s: float) -> list[CollapseEvent]:
        """Break every nearby intact lid whose vertical load from the rover exceeds its limit.

        The load is summed per rover link (one wheel at a time, as a crust breaks under a
        wheel), from pybullet's contact normal forces projected on G's z.
        """
        events: list[CollapseEvent] = []
        for k, fp in enumerate(self.patches):
            lid = self.lid_ids[k]
            if lid is None or math.hypot(rover_xy[0] - fp.x, rover_xy[1] - fp.y) > NEAR_PATCH_M + fp.radius_m:
                continue
            loads: dict[int, float] = {}
            for c in p.getContactPoints(bodyA=rover_id, bodyB=lid, physicsClientId=self.client):
                # c[7] is the contact normal on B (the lid), pointing towards A (the rover).
                loads[c[3]] = loads.get(c[3], 0.0) + float(c[9]) * float(c[7][2])
            peak = max(loads.values(), default=0.0)
            if peak > fp.break_load_n:
                p.removeBody(lid, physicsClientId=self.client)
                self.lid_ids[k] = None
                ev = CollapseEvent(t_s=t_s, patch_index=k, x=fp.x, y=fp.y, load_n=peak)
                events.append(ev)
                self.collapses.append(ev)
        return events


PIT_WALL_BELOW_SURFACE_M = 0.01
"""The pit's ring wall ends this far below the surrounding surface (m)."""


def _pit_mesh(lid_v: np.ndarray, lid_t: np.ndarray, fp: FragilePatch) -> tuple[np.ndarray, np.ndarray]:
    """The hole under a lid: the lid surface lowered by the depth, plus a ring wall."""
    floor_v = lid_v - np.array([0.0, 0.0, fp.depth_m])
    ang = np.linspace(0.0, 2.0 * math.pi, PIT_WALL_SEGMENTS, endpoint=False)
    ring = np.stack([fp.x + fp.radius_m * np.cos(ang), fp.y + fp.radius_m * np.sin(ang)], axis=1)
    nearest = np.argmin(np.linalg.norm(lid_v[None, :, :2] - ring[:, None, :], axis=2), axis=1)
    # The wall's top stays 1 cm under the surface: at +5 cm (as first written) it was an
    # invisible fence round every patch, unseen by the survey, that snagged wheels and hubs.
    top_z = lid_v[nearest, 2] - PIT_WALL_BELOW_SURFACE_M
    bot_z = lid_v[nearest, 2] - fp.depth_m - 0.05
    top = np.column_stack([ring, top_z])
    bot = np.column_stack([ring, bot_z])
    base = len(floor_v)
    n = PIT_WALL_SEGMENTS
    wall_t = []
    for s in range(n):
        a, b = s, (s + 1) % n
        wall_t.append([base + a, base + n + a, base + b])
        wall_t.append([base + b, base + n + a, base + n + b])
    verts = np.vstack([floor_v, top, bot])
    tris = np.vstack([lid_t, np.asarray(wall_t, dtype=np.int64)])
    return verts, tris
