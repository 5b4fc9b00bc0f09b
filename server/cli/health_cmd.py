"""``rover health``: exit 0 when the API and the console both answer (the docker healthcheck).

Asks ``GET /api/v1/health`` on the API port and ``GET /`` on the console port of this machine
(ports from ``ROVER_PORT`` / ``ROVER_CONSOLE_PORT`` unless given); prints what failed.
"""

from __future__ import annotations

import argparse
import sys
import urllib.error
import urllib.request

from server.api.settings import Settings


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("health", help="check that the API and the console answer")
    p.add_argument("--port", type=int, default=None, help="API port (default ROVER_PORT)")
    p.add_argument("--console-port", type=int, default=None,
                   help="console port (default ROVER_CONSOLE_PORT)")
    p.add_argument("--no-console", action="store_true", help="check the API only")
    p.add_argument("--timeout", type=float, default=3.0, help="seconds per request")
    p.set_defaults(func=_run)


def check(urls: dict[str, str], timeout_s: float) -> list[str]:
    """The problems found asking each URL (empty when every one answers 200)."""
    problems = []
    for name, url in urls.items():
        try:
            with urllib.request.urlopen(url, timeout=timeout_s) as r:  # noqa: S310 (loopback)
                if r.status != 200:
                    problems.append(f"{name} ({url}) answered {r.status}")
        except (urllib.error.URLError, OSError) as exc:
            problems.append(f"{name} ({url}) does not answer: {exc}")
    return problems


def _run(args: argparse.Namespace) -> int:
    s = Settings()
    urls = {"api": f"http://127.0.0.1:{args.port or s.port}/api/v1/health"}
    if not args.no_console:
        urls["console"] = f"http://127.0.0.1:{args.console_port or s.console_port}/"
    problems = check(urls, args.timeout)
    for p in problems:
        print(f"rover health: {p}", file=sys.stderr)
    if not problems:
        print("rover health: ok (" + ", ".join(urls) + ")")
    return 1 if problems else 0
