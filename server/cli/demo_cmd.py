"""``rover demo``: the main job that ``make demo`` runs."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("demo", help="run the main job on the built-in site")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from server.autonomy.rover_spec import DEFAULT_SPEC

    print(json.dumps({"rover_spec": asdict(DEFAULT_SPEC)}, indent=2, default=str))
    return 0
