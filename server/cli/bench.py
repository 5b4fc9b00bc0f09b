"""The shared ``rover bench`` group: each benchmark module adds its own sub-command.

Benchmarks print one JSON object on stdout so results can be recorded and compared.
"""

from __future__ import annotations

import argparse


def bench_subparsers(subparsers: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """Return the ``bench`` group's sub-parsers, creating the group on first use."""
    for choice, parser in subparsers.choices.items():
        if choice == "bench":
            return parser._europa_bench_group  # type: ignore[attr-defined]
    bench = subparsers.add_parser("bench", help="benchmarks (JSON on stdout)")
    group = bench.add_subparsers(dest="bench_command", required=True)
    bench._europa_bench_group = group  # type: ignore[attr-defined]
    return group
