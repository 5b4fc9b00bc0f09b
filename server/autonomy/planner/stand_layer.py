"""Where the rover can stand: a traversability layer settled once per map and stored with it.

The layer settles the rover at the centre of every ``cell_m`` (0.25 m) cell of the map at
``yaws`` (8) headings, with the planner's own ``Settler``, and keeps each pose's settle
reason and mode. From it:

- ``stand_mask(policy)``: (nx, ny) cells where the rover stands at some heading under a mode
  policy (``ModePolicy``);
- ``nearest_standable(x, y, ...)``: the nearest such cell, optionally only among the cells
  connected (8-neighbour, through standable cells) to a start: the goal check's hint;
- ``near_standable(x, y)``: points within two cells of a standable cell (the sampler keeps
  only surface points there; it still settles every sample it hands out, so the layer never
  makes a state valid, it only stops sampling where nothing stands).

It is keyed by a fingerprint of the map's grids (``map_key``) and of the rover and settle
numbers, saved as ``stand_layer.npz`` in the map's cache folder (``metadata["cache_dir"]``)
when it has one, and rebuilt when the key differs: a rebuilt map gets a new layer. A Settler
with keep-outs (``Settler.with_keep_outs``) gets the base map's layer with only the cells
near its pillars settled again (``patch_for_keep_outs``). Frames: G; metres and radians.
"""

from __future__ import annotations

import hashlib
import os
import time
import weakref
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from server.autonomy.errors import InvalidInput
from server.autonomy.keep_out_grid import keep_out_zone
from server.autonomy.mode_policy import ModePolicy
from server.autonomy.settle import Settler
from server.autonomy.settle_types import SettleReason

LAYER_FILE = "stand_layer.npz"
LAYER_VERSION = 2


@dataclass(frozen=True)
class StandLayerConfig:
    """Grid of the stand layer: cell edge (m) and headings per cell."""

    cell_m: float = 0.25
    yaws: int = 8


def map_key(settler: Settler, config: StandLayerConfig) -> str:
    """Fingerprint of the map's grids, the rover and settle numbers and the layer grid.

    The voxel states are hashed whole, the signed distances every 7th value (a rebuilt map
    changes both over whole regions; hashing all 4-byte distances of a 40 m map costs
    about a second under load, the states and the sample a fifth of that). Kept per
    Settler (the stand layer and the lattice graph both ask)."""
    held = _KEYS.setdefault(settler, {})
    if config not in held:
        held[config] = _map_key(settler, config)
    return held[config]


def _map_key(settler: Settler, config: StandLayerConfig) -> str:
    h = hashlib.blake2b(digest_size=16)
    tmap = settler.map
    sdf = np.asarray(tmap.sdf)
    h.update(repr(sdf.shape).encode())
    for arr in (np.ascontiguousarray(tmap.state), np.ascontiguousarray(sdf.reshape(-1)[::7]),
                np.asarray(tmap.origin, dtype=float)):
        h.update(arr.data)
    h.update(repr((float(tmap.resolution_m), float(tmap.truncation_m), asdict(settler.spec),
                   asdict(settler.config), asdict(config), LAYER_VERSION)).encode())
    return h.hexdigest()


@dataclass
class StandLayer:
    """Settle outcome of every (cell, heading) of one map.

    Attributes:
        origin_xy: (2,) centre of cell (0, 0) in G (m).
        cell_m: Cell edge (m).
        yaw_values: (yaws,) headings settled (rad).
        reason: (nx, ny, yaws) int8 ``SettleReason`` codes.
        mode: (nx, ny, yaws) int8 settled mode codes.
        key: ``map_key`` of the map and numbers it was built for.
        build_s: Wall time of the build (s); 0 when loaded.
    """

    origin_xy: np.ndarray
    cell_m: float
    yaw_values: np.ndarray
    reason: np.ndarray
    mode: np.ndarray
    key: str
    build_s: float = 0.0

    @property
    def nbytes(self) -> int:
        return int(self.reason.nbytes + self.mode.nbytes)

    def stand_mask(self, policy: ModePolicy = ModePolicy.BOTH) -> np.ndarray:
        """(nx, ny) True where some heading settles and is allowed under ``policy``."""
        return np.asarray(policy.allowed(self.reason == SettleReason.OK, self.mode).any(axis=2))

    def cell_of(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices of points (clipped into the grid)."""
        nx, ny = self.reason.shape[:2]
        i = np.clip(np.rint((np.asarray(x) - self.origin_xy[0]) / self.cell_m).astype(np.int64), 0, nx - 1)
        j = np.clip(np.rint((np.asarray(y) - self.origin_xy[1]) / self.cell_m).astype(np.int64), 0, ny - 1)
        return i, j

    def near_standable(self, x: np.ndarray, y: np.ndarray, policy: ModePolicy = ModePolicy.BOTH,
                       grow_cells: int = 2) -> np.ndarray:
        """(N,) True where a standable cell lies within ``grow_cells`` cells of a point's cell
        (a margin: the layer settles cell centres at a few headings, so a narrow place where
        the rover stands at one heading only can lie in a cell the layer marks unstandable)."""
        size = 2 * int(grow_cells) + 1
        grown = ndimage.binary_dilation(self.stand_mask(policy), structure=np.ones((size, size), dtype=bool))
        i, j = self.cell_of(x, y)
        return grown[i, j]

    def regions(self, policy: ModePolicy = ModePolicy.BOTH) -> np.ndarray:
        """(nx, ny) int labels of the 8-connected regions of standable cells (0: none)."""
        labels, _ = ndimage.label(self.stand_mask(policy), structure=np.ones((3, 3), dtype=bool))
        return labels

    def connected(self, a: tuple[float, float], b: tuple[float, float],
                  policy: ModePolicy = ModePolicy.BOTH) -> bool:
        """True when the standable cells nearest to points a and b lie in one region."""
        na, nb = self.nearest_standable(*a, policy), self.nearest_standable(*b, policy)
        if na is None or nb is None:
            return False
        labels = self.regions(policy)
        (ia, ib), (ja, jb) = self.cell_of(np.array([na[0], nb[0]]), np.array([na[1], nb[1]]))
        return bool(labels[ia, ja] == labels[ib, jb])

    def nearest_standable(self, x: float, y: float, policy: ModePolicy = ModePolicy.BOTH,
                          connected_to: tuple[float, float] | None = None) -> tuple[float, float] | None:
        """Centre (x, y) of the standable cell nearest to (x, y), or None if there is none.

        With ``connected_to``, only cells in the same 8-connected region of standable cells
        as the cell nearest to that point (a start) count: ground the rover might reach
        from there (a necessary condition, not a plan)."""
        mask = self.stand_mask(policy)
        if connected_to is not None:
            labels = self.regions(policy)
            near = self.nearest_standable(connected_to[0], connected_to[1], policy)
            if near is None:
                return None
            si, sj = self.cell_of(np.array([near[0]]), np.array([near[1]]))
            mask = labels == labels[int(si[0]), int(sj[0])]
        ii, jj = np.nonzero(mask)
        if ii.size == 0:
            return None
        cx = self.origin_xy[0] + ii * self.cell_m
        cy = self.origin_xy[1] + jj * self.cell_m
        k = int(np.argmin(np.hypot(cx - x, cy - y)))
        return float(cx[k]), float(cy[k])

    def save(self, path: Path) -> None:
        """Write the layer to ``path`` (a temporary file, then an atomic rename)."""
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, origin_xy=self.origin_xy, cell_m=self.cell_m, yaw_values=self.yaw_values,
                                reason=self.reason, mode=self.mode, key=np.array(self.key))
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path) -> StandLayer:
        with np.load(path) as f:
            return cls(np.asarray(f["origin_xy"], dtype=float), float(f["cell_m"]),
                       np.asarray(f["yaw_values"], dtype=float), np.asarray(f["reason"], dtype=np.int8),
                       np.asarray(f["mode"], dtype=np.int8), str(f["key"]))


def build_stand_layer(settler: Settler, config: StandLayerConfig | None = None, key: str | None = None) -> StandLayer:
    """Settle every cell centre at every heading (compiled settle, one batch per 100 k poses).

    Raises:
        InvalidInput: a cell size that is not positive or fewer than one heading.
    """
    cfg = config or StandLayerConfig()
    if not (np.isfinite(cfg.cell_m) and cfg.cell_m > 0) or cfg.yaws < 1:
        raise InvalidInput(f"stand layer needs cell_m > 0 and yaws >= 1, got {cfg.cell_m}, {cfg.yaws}")
    t0 = time.perf_counter()
    lk = settler.lookup
    origin = lk.bounds_min[:2] + cfg.cell_m / 2
    nx = max(1, int(np.floor((lk.bounds_max[0] - origin[0]) / cfg.cell_m)) + 1)
    ny = max(1, int(np.floor((lk.bounds_max[1] - origin[1]) / cfg.cell_m)) + 1)
    yaw_values = -np.pi + np.arange(cfg.yaws) * (2 * np.pi / cfg.yaws)
    gi, gj, gk = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(cfg.yaws), indexing="ij"))
    x, y, yaw = origin[0] + gi * cfg.cell_m, origin[1] + gj * cfg.cell_m, yaw_values[gk]
    reason = np.empty(x.size, dtype=np.int8)
    mode = np.empty(x.size, dtype=np.int8)
    for s in range(0, x.size, 100_000):
        res = settler.settle(x[s:s + 100_000], y[s:s + 100_000], yaw[s:s + 100_000])
        reason[s:s + 100_000], mode[s:s + 100_000] = res.reason, res.mode
    return StandLayer(origin, float(cfg.cell_m), yaw_values, reason.reshape(nx, ny, cfg.yaws),
                      mode.reshape(nx, ny, cfg.yaws), key or map_key(settler, cfg),
                      time.perf_counter() - t0)


_LAYERS: weakref.WeakKeyDictionary[Settler, dict[StandLayerConfig, StandLayer]] = weakref.WeakKeyDictionary()
_KEYS: weakref.WeakKeyDictionary[Settler, dict[StandLayerConfig, str]] = weakref.WeakKeyDictionary()


def stand_layer_for(settler: Settler, config: StandLayerConfig | None = None) -> StandLayer:
    """The map's layer: kept per Settler; loaded from the map's cache folder when the key
    matches, else built (and saved there when the map has a writable cache folder)."""
    cfg = config or StandLayerConfig()
    held = _LAYERS.setdefault(settler, {})
    if cfg not in held:
        held[cfg] = (patch_for_keep_outs(stand_layer_for(settler.base, cfg), settler) if settler.keep_outs
                     else _load_or_build(settler, cfg))
    return held[cfg]


def keep_out_cells(layer: StandLayer, settler: Settler) -> np.ndarray:
    """(nx, ny) bool: the layer's cells whose settles a keep-out Settler's pillars may change."""
    nx, ny = layer.reason.shape[:2]
    cx = layer.origin_xy[0] + np.arange(nx) * layer.cell_m
    cy = layer.origin_xy[1] + np.arange(ny) * layer.cell_m
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    return keep_out_zone(settler, gx.ravel(), gy.ravel()).reshape(nx, ny)


def patch_for_keep_outs(layer: StandLayer, settler: Settler) -> StandLayer:
    """The base map's layer with the cells near a keep-out Settler's pillars settled again on
    it (``keep_out_cells``): equal to the layer built on the map with the pillars written
    in, at the cost of those cells only. Never saved (it is not the cached map's)."""
    t0 = time.perf_counter()
    reason, mode = layer.reason.copy(), layer.mode.copy()
    ii, jj = np.nonzero(keep_out_cells(layer, settler))
    k = layer.yaw_values.size
    if ii.size:
        x = np.repeat(layer.origin_xy[0] + ii * layer.cell_m, k)
        y = np.repeat(layer.origin_xy[1] + jj * layer.cell_m, k)
        yaw = np.tile(layer.yaw_values, ii.size)
        res = settler.settle(x, y, yaw)
        reason[ii, jj] = res.reason.reshape(-1, k)
        mode[ii, jj] = res.mode.reshape(-1, k)
    digest = hashlib.blake2b(repr([(q.x, q.y, q.radius_m, q.z_top_m) for q in settler.keep_outs]).encode(),
                             digest_size=8).hexdigest()
    return StandLayer(layer.origin_xy, layer.cell_m, layer.yaw_values, reason, mode,
                      f"{layer.key}+keep-outs:{digest}", time.perf_counter() - t0)


def _load_or_build(settler: Settler, cfg: StandLayerConfig) -> StandLayer:
    key = map_key(settler, cfg)
    folder: Any = getattr(settler.map, "metadata", {}).get("cache_dir")
    path = Path(folder) / LAYER_FILE if folder else None
    if path is not None and path.is_file():
        try:
            layer = StandLayer.load(path)
            if layer.key == key:
                return layer
        except (OSError, ValueError, KeyError):
            pass  # a damaged or foreign file: rebuild it
    layer = build_stand_layer(settler, cfg, key)
    if path is not None and os.access(path.parent, os.W_OK):
        layer.save(path)
    return layer
