"""``rover``: the europa-nav command line.

Each sub-command lives in its own module under ``server.cli`` that exposes
``register(subparsers)``; the module adds its parser and sets ``func`` to a callable taking
the parsed namespace and returning an exit code. Heavy imports happen inside ``func``.

The process ends with ``os._exit`` after flushing output: ompl 1.7.0, open3d and pybullet
loaded in one process can crash in their C++ destructors at interpreter exit (seen here as
"double free" / "corrupted size"), and a command that did its work must still exit 0.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from server.autonomy.errors import EuropaNavError

# Sub-command modules, in help order.
COMMAND_MODULES: tuple[str, ...] = (
    "server.cli.demo_cmd",
    "server.cli.serve_cmd",
    "server.cli.mission_cmd",
    "server.cli.site_cmd",
    "server.cli.bench_sites_cmd",
    "server.cli.bench_mission_cmd",
    "server.cli.bench_memory_cmd",
    "server.cli.bench_api_cmd",
    "server.cli.bench_api_plan_cmd",
    "server.cli.bench_slam_cmd",
    "server.cli.campaign_cmd",
    "server.cli.energy_cmd",
    "server.cli.report_cmd",
    "server.cli.plan_cmd",
    "server.cli.bench_planner_cmd",
    "server.cli.bench_conservatism_cmd",
    "server.cli.bench_conservatism_calibrate_cmd",
    "server.cli.map_cmd",
    "server.cli.bench_map_cmd",
    "server.cli.sim_cmd",
    "server.cli.bench_sim_cmd",
    "server.cli.health_cmd",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rover", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def run(argv: Sequence[str] | None = None) -> int:
    """Parse and run one command; returns its exit code (used by tests)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    # The command as typed, for the provenance stamped into stored results.
    args.command_line = "rover " + " ".join(sys.argv[1:] if argv is None else argv)
    try:
        return int(args.func(args) or 0)
    except EuropaNavError as exc:
        print(f"rover: error: {exc}", file=sys.stderr)
        return 2


def main(argv: Sequence[str] | None = None) -> None:
    try:
        code = run(argv)
    except SystemExit as exc:  # argparse's --help and usage errors
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    main()
