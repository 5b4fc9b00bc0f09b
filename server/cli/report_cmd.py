"""``rover report status``: the status page from stored JSON results.

    rover report status [RESULT ...] [--out docs/status.md] [--json]

Each RESULT is a JSON file (a benchmark's ``--json`` output, a campaign's ``report.json``)
or a folder of them (default: ``docs/results``). The page lists each result's numbers,
seeds, commit and date, and marks stale every result not produced at the current commit
(``server/campaign/status.py``).
"""

from __future__ import annotations

import argparse
import json

from server.campaign.provenance import code_commit
from server.campaign.status import write_status

DEFAULT_RESULTS = "docs/results"
DEFAULT_OUT = "docs/status.md"


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("report", help="pages written from stored results")
    sub = p.add_subparsers(dest="report_command", required=True)
    s = sub.add_parser("status", help="the status page: stored results, their commits, "
                                      "stale ones marked")
    s.add_argument("results", nargs="*", default=[DEFAULT_RESULTS],
                   help=f"result files or folders (default {DEFAULT_RESULTS})")
    s.add_argument("--out", default=DEFAULT_OUT, help=f"page written (default {DEFAULT_OUT})")
    s.add_argument("--json", action="store_true", help="(a JSON summary is always printed)")
    s.set_defaults(func=_status)


def _status(args: argparse.Namespace) -> int:
    head = code_commit()[0]
    out, entries = write_status(args.results, args.out, head=head)
    print(json.dumps({
        "status": str(out), "commit": head, "results": len(entries),
        "stale": [str(e.path) for e in entries if e.stale(head)],
        "current": [str(e.path) for e in entries if not e.stale(head)],
    }, indent=2))
    return 0
