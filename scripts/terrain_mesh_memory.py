"""What PyBullet holds for a site's terrain, built three ways (each in a fresh process).

    PYTHONPATH=. python scripts/terrain_mesh_memory.py [--site 1] [--size 40]

- ``mem``: the simulator's way (server/sim/terrain_body.py): in-memory triangle-mesh tiles
  (``GEOM_MESH`` vertices + indices, ``GEOM_FORCE_CONCAVE_TRIMESH``);
- ``obj``: the same tiles written to OBJ files and loaded by file name;
- ``heightfield``: the site's heightfield as one ``GEOM_HEIGHTFIELD`` (no overhang slabs
  and no fragile lids; the lower bound of that route).

Prints the RSS added (after ``malloc_trim``) and the bytes per triangle. Backs the finding
in docs/benchmarks.md (issue 20) that no other PyBullet route holds the terrain in less.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import subprocess
import sys
import tempfile

MODES = ("mem", "obj", "heightfield")


def _measure(mode: str, site_id: int, size_m: float) -> None:
    import numpy as np
    import psutil
    import pybullet as p

    from server.sim.sites import generate_site
    from server.sim.terrain_body import _compact, tile_triangles

    proc = psutil.Process()
    site = generate_site(site_id, 0, size_m)
    verts = np.asarray(site.vertices, float)
    tris = np.asarray(site.triangles, np.int64)
    client = p.connect(p.DIRECT)
    tiles = [_compact(verts, tris[idx]) for idx in tile_triangles(verts, tris)]
    files = []
    tmp = tempfile.mkdtemp(prefix="terrain_obj_")
    if mode == "obj":
        for k, (v, t) in enumerate(tiles):
            files.append(os.path.join(tmp, f"tile{k}.obj"))
            with open(files[-1], "w") as fh:
                fh.write("".join(f"v {a!r} {b!r} {c!r}\n" for a, b, c in v.astype(np.float32)))
                fh.write("".join(f"f {a} {b} {c}\n" for a, b, c in t + 1))
    trim = ctypes.CDLL("libc.so.6").malloc_trim
    trim(0)
    r0 = proc.memory_info().rss
    if mode == "heightfield":
        h = site.heightfield_m
        n = h.shape[0]
        res = site.resolution_m
        shape = p.createCollisionShape(p.GEOM_HEIGHTFIELD, meshScale=[res, res, 1.0],
                                       heightfieldData=h.T.ravel().tolist(),
                                       numHeightfieldRows=n, numHeightfieldColumns=n,
                                       physicsClientId=client)
        p.createMultiBody(0.0, shape, physicsClientId=client)
        n_tris = 2 * (n - 1) ** 2
    else:
        for k, (v, t) in enumerate(tiles):
            if mode == "obj":
                shape = p.createCollisionShape(p.GEOM_MESH, fileName=files[k],
                                               flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                                               physicsClientId=client)
            else:
                shape = p.createCollisionShape(p.GEOM_MESH, vertices=v.tolist(),
                                               indices=t.reshape(-1).astype(int).tolist(),
                                               flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                                               physicsClientId=client)
            p.createMultiBody(0.0, shape, physicsClientId=client)
        n_tris = len(tris)
    trim(0)
    added = proc.memory_info().rss - r0
    print(f"{mode:12s} {added / 2**20:7.1f} MB  {added / n_tris:6.0f} B per triangle "
          f"({n_tris} triangles)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--size", type=float, default=40.0)
    ap.add_argument("--mode", choices=MODES, default=None, help="one mode, in this process")
    args = ap.parse_args()
    if args.mode is not None:
        _measure(args.mode, args.site, args.size)
        return
    for mode in MODES:
        subprocess.run([sys.executable, __file__, "--site", str(args.site), "--size",
                        str(args.size), "--mode", mode], check=True)


if __name__ == "__main__":
    main()
