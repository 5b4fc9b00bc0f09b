"""The map's lattice graph: built once per map over the whole map and stored with it.

``lattice_seed`` searches a traversability graph (``traversability.py``: 0.5 m grid x 8
headings, drive and turn edges checked by the planner's own motion checker). Built per
query box it cost 8-30 s at each plan that needed it; over a 40 m map it costs about 5 CPU
seconds (17 s wall at load 8 on 2 cores, site 2: 46,597 nodes, 81,643 edges), and it only
depends on the map, the rover, the mode policy and the motion checker's numbers. So it is
built once, over the whole map, and saved as ``lattice_graph_<policy>.npz`` in the map's
cache folder (``metadata["cache_dir"]``, as ``stand_layer.npz``), keyed by the stand layer's
map fingerprint (``stand_layer.map_key``) and those numbers; a rebuilt map (a new key) gets
a new graph. Keep-outs never rebuild it: ``traversability.patch_for_keep_outs`` patches it.
Frames: G; metres and radians.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from scipy import sparse

from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.sampler import StateValidity
from server.autonomy.planner.stand_layer import StandLayerConfig, map_key
from server.autonomy.planner.traversability import (
    GraphConfig,
    TraversabilityGraph,
    build_traversability_graph,
)

GRAPH_VERSION = 2  # 2: the nodes' modes are stored with the graph


def graph_key(validity: StateValidity, checker: MotionChecker, config: GraphConfig) -> str:
    """Fingerprint of the map (``map_key``), the mode policy, the motion checker's numbers
    and the grid: what a stored graph was checked under."""
    h = hashlib.blake2b(digest_size=16)
    h.update(map_key(validity.settler, StandLayerConfig()).encode())
    h.update(repr((checker.policy.value, asdict(checker.config), checker._params.tolist(),
                   asdict(config), GRAPH_VERSION)).encode())
    if checker.cost_grid.classes is not None:  # learned mode costs: the driven modes depend on them
        h.update(checker.cost_grid.weights.tobytes())
    return h.hexdigest()


def graph_path(settler: Any, checker: MotionChecker) -> Path | None:
    """Where the map's graph for this mode policy is stored; None for a map without a cache folder."""
    folder = (getattr(settler.map, "metadata", None) or {}).get("cache_dir")
    return Path(folder) / f"lattice_graph_{checker.policy.value}.npz" if folder else None


def save_graph(graph: TraversabilityGraph, key: str, path: Path) -> None:
    """Write the graph (a temporary file, then an atomic rename)."""
    adj = graph.adjacency.tocsr()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        extra: dict[str, Any] = {} if graph.active is None else {"active": np.packbits(graph.active)}
        np.savez_compressed(fh, poses=graph.poses, indptr=adj.indptr.astype(np.int64),
                            indices=adj.indices.astype(np.int32), key=np.array(key), **extra)
    os.replace(tmp, path)


def load_graph(path: Path, key: str, config: GraphConfig) -> TraversabilityGraph | None:
    """The stored graph if its key matches, else None (a damaged file counts as none)."""
    try:
        with np.load(path) as f:
            if str(f["key"]) != key:
                return None
            poses = np.asarray(f["poses"], dtype=float)
            indptr, indices = np.asarray(f["indptr"]), np.asarray(f["indices"])
            active = np.unpackbits(f["active"], count=poses.shape[0]).astype(bool) if "active" in f else None
    except (OSError, ValueError, KeyError):
        return None
    n = poses.shape[0]
    adj = sparse.csr_matrix((np.ones(indices.size, dtype=np.int8), indices, indptr), shape=(n, n))
    return TraversabilityGraph(poses, adj, config, active)


def map_graph(validity: StateValidity, checker: MotionChecker, bounds_xy: Any,
              config: GraphConfig) -> TraversabilityGraph | None:
    """The whole map's graph from its cache folder, built and saved there if missing or
    stale; None when the map has no cache folder (a test map, a SLAM local map) or the
    settler carries keep-outs (graphs are built on the base map only)."""
    settler = validity.settler
    path = graph_path(settler, checker)
    if path is None or settler.keep_outs:
        return None
    key = graph_key(validity, checker, config)
    if path.is_file():
        graph = load_graph(path, key, config)
        if graph is not None:
            return graph
    graph = build_traversability_graph(validity, checker, bounds_xy, config)
    if os.access(path.parent, os.W_OK):
        save_graph(graph, key, path)
    return graph
