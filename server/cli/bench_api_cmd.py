"""``rover bench api``: GET mission status latency while the rover drives (JSON on stdout).

Starts ``rover serve`` as a separate process (as in production: the client does not share
the server's interpreter), starts a mission on the server's site, waits until telemetry
shows the rover driving, then polls ``GET /api/v1/missions/{id}`` and records each wall
latency. Each run cancels its mission at the end. Reports per-run and median p50/p95/p99.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import secrets
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from server.campaign.provenance import provenance
from server.cli.bench import bench_subparsers

ROOT = Path(__file__).resolve().parents[2]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = bench_subparsers(subparsers).add_parser(
        "api", help="GET mission status latency while a mission drives")
    p.add_argument("--site", type=int, default=1)
    p.add_argument("--size-m", type=float, default=16.0, help="site side (m)")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--requests", type=int, default=200, help="GETs per run")
    p.add_argument("--interval-s", type=float, default=0.02, help="pause between GETs (s)")
    p.add_argument("--localizer", choices=("truth", "slam"), default="slam")
    p.add_argument("--drive-timeout-s", type=float, default=300.0,
                   help="how long to wait for the rover to start driving (s)")
    p.add_argument("--json", action="store_true", help="(output is always JSON)")
    p.set_defaults(func=_run)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def percentile(values: list[float], q: float) -> float:
    """Nearest-rank percentile (q in [0, 100]) of a non-empty list."""
    s = sorted(values)
    k = max(0, min(len(s) - 1, int(round(q / 100.0 * len(s) + 0.5)) - 1))
    return s[k]


def _wait_health(client: Any, base: str, timeout_s: float) -> None:
    import httpx  # the HTTP client: only for this benchmark

    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            if client.get(f"{base}/api/v1/health", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise RuntimeError(f"the server at {base} did not come up within {timeout_s:.0f} s")


def _one_run(client: Any, base: str, args: argparse.Namespace) -> dict[str, Any]:
    r = client.post(f"{base}/api/v1/missions",
                    json={"options": {"localizer": args.localizer, "plan_time_s": 2.0}})
    r.raise_for_status()
    mid = r.json()["id"]
    end = time.monotonic() + args.drive_timeout_s
    while True:
        m = client.get(f"{base}/api/v1/missions/{mid}").json()
        tel = m.get("telemetry") or {}
        if m["status"] != "running" and m["status"] != "queued":
            raise RuntimeError(f"mission {mid} ended ({m['status']}: {m['detail'][:200]}) "
                               "before it drove")
        if tel.get("tracker_state") in ("drive", "steer") and (tel.get("distance_m") or 0) > 0:
            break
        if time.monotonic() > end:
            raise RuntimeError(f"mission {mid} did not start driving within "
                               f"{args.drive_timeout_s:.0f} s")
        time.sleep(0.2)
    lat_ms: list[float] = []
    driving = 0
    for _ in range(args.requests):
        t0 = time.perf_counter()
        m = client.get(f"{base}/api/v1/missions/{mid}")
        lat_ms.append((time.perf_counter() - t0) * 1000.0)
        body = m.json()
        if body["status"] == "running":
            driving += 1
        time.sleep(args.interval_s)
    client.post(f"{base}/api/v1/missions/{mid}/cancel", json={})
    deadline = time.monotonic() + 60
    while client.get(f"{base}/api/v1/missions/{mid}").json()["status"] in ("running", "queued"):
        if time.monotonic() > deadline:
            break
        time.sleep(0.2)
    return {"mission_id": mid, "requests": len(lat_ms), "while_running": driving,
            "p50_ms": percentile(lat_ms, 50), "p95_ms": percentile(lat_ms, 95),
            "p99_ms": percentile(lat_ms, 99), "max_ms": max(lat_ms),
            "mean_ms": statistics.fmean(lat_ms)}


@contextlib.contextmanager
def served(site: int, size_m: float, env_extra: dict[str, str] | None = None,
           client_timeout_s: float = 30.0) -> Iterator[tuple[Any, str]]:
    """A ``rover serve`` process for ``site`` (fresh database, random token, free port) and an
    authorised httpx client: yields (client, base URL); the server is stopped on exit."""
    import httpx  # the HTTP client: only for the benchmarks

    port = _free_port()
    with tempfile.TemporaryDirectory(prefix="rover-bench-api-") as tmp:
        token = secrets.token_urlsafe(16)
        env = {**os.environ, "PYTHONPATH": str(ROOT), "ROVER_DB_PATH": f"{tmp}/db.sqlite3",
               "ROVER_SITE_SIZE_M": str(size_m), "ROVER_API_TOKEN": token, **(env_extra or {})}
        proc = subprocess.Popen(
            [sys.executable, "-m", "server.cli.main", "serve", "--port", str(port),
             "--site", str(site), "--no-console"],
            cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        base = f"http://127.0.0.1:{port}"
        try:
            with httpx.Client(timeout=client_timeout_s,
                              headers={"Authorization": f"Bearer {token}"}) as client:
                _wait_health(client, base, 600)
                yield client, base
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(60)
            except subprocess.TimeoutExpired:
                proc.kill()


def _run(args: argparse.Namespace) -> int:
    with served(args.site, args.size_m) as (client, base):
        runs = [_one_run(client, base, args) for _ in range(args.runs)]
    out = {"bench": "api", "site": args.site, "size_m": args.size_m,
           "localizer": args.localizer, "runs": runs,
           "median_p50_ms": statistics.median(r["p50_ms"] for r in runs),
           "median_p95_ms": statistics.median(r["p95_ms"] for r in runs),
           "median_p99_ms": statistics.median(r["p99_ms"] for r in runs),
           "target_p95_ms": 50.0}
    out["pass"] = out["median_p95_ms"] <= 50.0
    out["provenance"] = provenance(getattr(args, "command_line", None))
    print(json.dumps(out, indent=2))
    return 0
