"""``rover demo``: the main job that ``make demo`` runs: the API and console on site 1.

Same as ``rover serve --site 1``; it prints the API, docs and console URLs.
"""

from __future__ import annotations

import argparse

from server.cli.serve_cmd import add_serve_arguments, serve

DEMO_SITE = 1


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("demo", help="serve the API and 3D console on site 1 (make demo)")
    add_serve_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    if args.site is None:
        args.site = DEMO_SITE
    return serve(args, banner="rover demo")
