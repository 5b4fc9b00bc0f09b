"""Where a site map's build time goes: per-stage wall and CPU seconds, and a cProfile.

    PYTHONPATH=. python scripts/profile_map_build.py [--site 1] [--size 40] [--seed 0]
        [--resolution 0.05] [--top 25] [--no-cprofile] [--json]

Generates the site, then builds its map in this process with ``build_site_map`` (survey,
ray integration, ESDF) and prints the stage timings the build records (the keys of
``rover bench map``: ``survey_cast_s``, ``integrate_carve_s``, ``esdf_edt_s``, ... with their
``*_cpu_s``), the peak RSS, and the ``--top`` functions by own time under cProfile.
cProfile's times are wall times of the calling thread: the ray casting (open3d), the EDT
(``edt``) and the compiled carving and column scans run on both cores, so compare the CPU
seconds of the stage table, not cProfile's, across machines or loads. The first run after a
change to ``server/autonomy/mapping/map_kernels.py`` includes numba's compile time (about
2 s; ``*_cpu_s`` of the stage that first calls a kernel); run twice. Backs "Mapping: where the
time goes" in docs/benchmarks.md (issue 20 item 4).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import resource
import sys
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--site", type=int, default=1)
    ap.add_argument("--size", type=float, default=40.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resolution", type=float, default=0.05)
    ap.add_argument("--top", type=int, default=25, help="functions to list by own time")
    ap.add_argument("--no-cprofile", action="store_true", help="stage timings only")
    ap.add_argument("--json", action="store_true", help="stage timings as JSON on stdout")
    args = ap.parse_args(argv)

    from server.sim.site_map import build_site_map
    from server.sim.sites import generate_site

    site = generate_site(args.site, seed=args.seed, size_m=args.size)
    prof = None if args.no_cprofile else cProfile.Profile()
    t0, c0 = time.perf_counter(), time.process_time()
    if prof is not None:
        prof.enable()
    build = build_site_map(site, resolution_m=args.resolution)
    if prof is not None:
        prof.disable()
    out = {
        "site_id": args.site, "size_m": args.size, "seed": args.seed,
        "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "rays_cast": build.rays_cast, "returns": build.returns,
        **build.timings_s,
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for key in sorted(k for k in out if k.endswith("_s") and not k.endswith("cpu_s")):
            cpu = out.get(key.removesuffix("_s") + "_cpu_s")
            print(f"{key:34s} {out[key]:8.2f} s wall" + ("" if cpu is None else f"  {cpu:8.2f} s CPU"))
        print(f"peak RSS {out['peak_rss_mb']:.0f} MB, {out['rays_cast']:,} rays, {out['returns']:,} returns")
        print("peak RSS so far at the end of each stage (MB): " + ", ".join(
            f"{k.removesuffix('_peak_rss_mb')} {v:.0f}" for k, v in out.items() if k.endswith("_peak_rss_mb")))
    if prof is not None:
        pstats.Stats(prof, stream=sys.stderr if args.json else sys.stdout).sort_stats("tottime").print_stats(args.top)
    sys.stdout.flush()
    os._exit(0)  # open3d can crash at interpreter exit


if __name__ == "__main__":
    raise SystemExit(main())
