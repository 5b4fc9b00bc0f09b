"""``rover bench conservatism``: the planner's verdicts against the physics (JSON on stdout).

Samples short straight motions (0.5-1.5 m) stratified over the site's true hazard classes,
judges each with the planner's motion validator and drives it in PyBullet, in passive and in
active mode, in parallel over the campaign backends; writes the report (Markdown, CSV, JSON,
figures) into ``--out`` and prints its summary. See docs/conservatism.md.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from server.autonomy.seeds import SEED_KINDS
from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers


def register(subparsers: argparse._SubParsersAction) -> None:
    group = bench_subparsers(subparsers)
    p = group.add_parser("conservatism", help="planner verdicts vs PyBullet outcomes on sampled motions")
    p.add_argument("--site", type=int, default=1, choices=(1, 2, 3))
    p.add_argument("--samples", type=int, default=60, help="motions sampled (each run in both modes)")
    p.add_argument("--seeds", choices=SEED_KINDS, default="evaluation",
                   help="seed kind of the site, sampler and simulator (default evaluation)")
    p.add_argument("--index", type=int, default=0, help="seed index in the protocol streams (default 0)")
    p.add_argument("--size", type=float, default=40.0, help="site size (m)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--ray-address", default=None, help="run the chunks on a Ray cluster instead")
    p.add_argument("--chunk", type=int, default=4, help="samples per worker task (default 4)")
    p.add_argument("--out", default=None,
                   help="report directory (default conservatism-site<N>-<seeds><index> here)")
    p.add_argument("--no-figures", action="store_true", help="skip the matplotlib figures")
    p.add_argument("--level-start", action="store_true",
                   help="set the simulated rover down level at each start (default: in the planner's settled tilt)")
    p.add_argument("--from-run", default=None, metavar="DIR",
                   help="rewrite the report of the run stored in DIR (its run.json) instead of running")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    # pybullet, ompl and the site generator: only when this runs
    from server.campaign.conservatism.output import write_report
    from server.campaign.conservatism.run import run_conservatism

    if args.from_run:
        return _rewrite(args, Path(args.from_run))
    t0 = time.perf_counter()
    run = run_conservatism(args.site, args.samples, args.seeds, args.index, args.size, args.workers,
                           args.ray_address, args.chunk, settled_start=not args.level_start)
    wall = time.perf_counter() - t0
    prov = provenance(getattr(args, "command_line", None))
    out = Path(args.out or f"conservatism-site{args.site}-{args.seeds}{args.index}")
    extra: dict[str, Any] = {"command": prov.get("command", ""), "commit": prov.get("commit", ""),
                             "wall_s": round(wall, 1), "workers": args.workers}
    written = write_report(run, out, extra, figures=not args.no_figures)
    return _print(written, out, prov)


def _rewrite(args: argparse.Namespace, run_dir: Path) -> int:
    # the site generator and matplotlib: only when this runs
    from server.campaign.conservatism.output import load_run, write_report

    run, meta = load_run(run_dir)
    prov = provenance(getattr(args, "command_line", None))
    extra: dict[str, Any] = {k: meta[k] for k in ("command", "commit", "wall_s", "workers") if k in meta}
    extra["rewritten_by"] = {"command": prov.get("command", ""), "commit": prov.get("commit", "")}
    out = Path(args.out) if args.out else run_dir
    written = write_report(run, out, extra, figures=not args.no_figures)
    return _print(written, out, prov)


def _print(written: dict[str, Any], out: Path, prov: dict[str, Any]) -> int:
    print(json.dumps({"bench": "conservatism", **written["meta"], "summary": written["summary"],
                      "out": str(out), "files": written["files"], "figures": written["figures"],
                      "provenance": prov}, indent=2))
    return 0
