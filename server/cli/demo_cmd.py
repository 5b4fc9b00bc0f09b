"""``rover demo``: the main job that ``make demo`` runs: the API and console.

Same as ``rover serve``: the site is ``--site``, else ``ROVER_SITE``, else the default site
(1, in :class:`server.api.settings.Settings`); it prints the API, docs and console URLs.
"""

from __future__ import annotations

import argparse

from server.cli.serve_cmd import add_serve_arguments, serve


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("demo", help="serve the API and 3D console (make demo)")
    add_serve_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    return serve(args, banner="rover demo")
