"""``rover campaign``: run a batch of simulated trials (paper Table I) and report them.

    rover campaign run SPEC|table1|recovery|smoke [--trials-scale F] [--workers N]
        [--ray-address A] [--start-method spawn|forkserver] [--retry-errors] [--no-report]
        --out DIR
    rover campaign report DIR [--no-figures]

``run`` stores every finished trial in DIR/campaign.sqlite (a rerun skips them), draws a
progress bar on stderr, writes the report into DIR when done and prints a JSON summary.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from typing import Any

from server.campaign.mission_trial import run_trial
from server.campaign.report import write_report
from server.campaign.runner import make_backend, run_campaign
from server.campaign.spec_loader import load_spec


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("campaign", help="run and report trial campaigns (Table I)")
    sub = p.add_subparsers(dest="campaign_command", required=True)
    r = sub.add_parser("run", help="run a campaign spec (file, 'table1', 'recovery' or 'smoke')")
    r.add_argument("spec", help="YAML/JSON spec file, or a built-in: table1, recovery, smoke")
    r.add_argument("--out", required=True, help="output folder (results, report)")
    r.add_argument("--trials-scale", type=float, default=1.0,
                   help="scale every cell's trial count (>= 1 trial per cell)")
    r.add_argument("--workers", type=int, default=2, help="local trials at once (default 2)")
    r.add_argument("--ray-address", default=None, help="run on this Ray cluster instead")
    r.add_argument("--start-method", default="spawn", choices=("spawn", "forkserver"))
    r.add_argument("--retry-errors", action="store_true", help="rerun trials stored as errors")
    r.add_argument("--no-report", action="store_true", help="do not write the report")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=_run)
    rep = sub.add_parser("report", help="write the report of a campaign folder")
    rep.add_argument("dir", help="a folder written by `rover campaign run`")
    rep.add_argument("--no-figures", action="store_true")
    rep.set_defaults(func=_report)


def _run(args: argparse.Namespace) -> int:
    spec = load_spec(args.spec)
    if args.trials_scale != 1.0:
        spec = spec.scaled(args.trials_scale)
    backend = make_backend(args.workers, args.ray_address, args.start_method)

    def _terminate(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt  # stop the trial processes too, keep what is stored

    signal.signal(signal.SIGTERM, _terminate)
    try:
        summary = run_campaign(spec, args.out, run_trial, backend,
                               retry_errors=args.retry_errors, progress=not args.no_progress,
                               command=args.command_line)
    except KeyboardInterrupt:
        print(f"rover: campaign interrupted; finished trials are kept in {args.out}: run the "
              "same command again to resume", file=sys.stderr)
        return 130
    out = {"campaign": spec.name, "out": args.out, "backend": backend.name,
           "total": summary.total, "ran": summary.ran, "skipped": summary.skipped,
           "errors": summary.errors, "wall_s": round(summary.wall_s, 1)}
    if not args.no_report:
        files = write_report(args.out)
        out["report"] = str(files.markdown)
        out["table1_missing"] = files.missing
    print(json.dumps(out, indent=2))
    return 0


def _report(args: argparse.Namespace) -> int:
    files = write_report(args.dir, figures=not args.no_figures)
    print(json.dumps({"report": str(files.markdown), "csv": [str(p) for p in files.csvs],
                      "figures": [str(p) for p in files.figures],
                      "table1_missing": files.missing, "notes": files.figure_notes}, indent=2))
    if files.missing:
        print(f"rover: warning: {len(files.missing)} Table I entries are empty", file=sys.stderr)
    return 0
