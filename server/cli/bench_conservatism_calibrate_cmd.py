"""``rover bench conservatism-calibrate``: re-judge stored conservatism runs with candidate
planner parameters (JSON on stdout).

No motion is driven again: each candidate set of RoverSpec values re-runs the motion kernel
on the stored samples of ``rover bench conservatism`` runs and pairs its verdicts with the
stored physics outcomes (``server/campaign/conservatism/calibrate.py``); the report lists the
false accepts and false rejects of every candidate and the one the written rule chooses.
See docs/conservatism.md, "Calibration".
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers


def register(subparsers: argparse._SubParsersAction) -> None:
    group = bench_subparsers(subparsers)
    p = group.add_parser("conservatism-calibrate",
                         help="re-judge stored conservatism runs with candidate planner parameters")
    p.add_argument("--runs", nargs="+", required=True, metavar="DIR",
                   help="folders of `rover bench conservatism` runs (each with its run.json)")
    p.add_argument("--grid", action="append", default=[], metavar="FIELD=V1,V2",
                   help="candidate values of a float RoverSpec field ('off' = -inf: test off); "
                        "repeat per field; default: the calibration's grid (calibrate.DEFAULT_GRID)")
    p.add_argument("--purpose", choices=("fit", "validate"), default="fit",
                   help="fit: tuning runs only; validate: evaluation runs only (default fit)")
    p.add_argument("--out", default=None, help="also write the JSON to this file")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    # the motion kernel, numba and the map cache: only when this runs
    from server.campaign.conservatism.calibrate import calibrate, parse_grid

    t0 = time.perf_counter()
    out = calibrate([Path(d) for d in args.runs], parse_grid(args.grid), args.purpose)
    doc = {"bench": "conservatism-calibrate", **out, "wall_s": round(time.perf_counter() - t0, 1),
           "provenance": provenance(getattr(args, "command_line", None))}
    text = json.dumps(doc, indent=1)
    if args.out:
        Path(args.out).write_text(text + "\n")
    print(text)
    return 0
