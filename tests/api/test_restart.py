"""Persistence across a restart: a real ``rover serve`` process is ``kill -9``-ed mid-mission.

The finished mission keeps its metrics, events and report; the one that was driving comes
back as ``interrupted`` with its partial record (metrics of its last sample, live events, the
track up to at most 1 s before the kill); the orphaned mission process stops on its own (its
pipe closed). A second server on the same database refuses to start while the first runs.
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient

from server.api.app import create_app
from server.api.settings import Settings
from tests.api.conftest import SITE_SIZE_M

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "restart-token"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(c: httpx.Client, url: str, pred, timeout_s: float) -> dict:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout_s
    last: dict = {}
    while time.monotonic() < end:
        try:
            last = c.get(url).json()
            if pred(last):
                return last
        except httpx.HTTPError:
            pass
        time.sleep(0.25)
    raise AssertionError(f"{url} never satisfied the condition; last: {last}")


def test_history_survives_a_killed_server(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    db = tmp_path / "rover.sqlite3"
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROVER_DB_PATH": str(db),
           "ROVER_SITE_SIZE_M": str(SITE_SIZE_M), "ROVER_API_TOKEN": TOKEN}
    proc = subprocess.Popen([sys.executable, "-m", "server.cli.main", "serve", "--port",
                             str(port), "--no-console"], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}/api/v1"
    opts = {"localizer": "truth", "plan_time_s": 1.0}
    try:
        with httpx.Client(timeout=30, headers={"Authorization": f"Bearer {TOKEN}"}) as c:
            _wait(c, f"{base}/health", lambda h: h.get("status") == "ok", 240)
            site = c.get(f"{base}/sites/1/mission").json()
            s = site["start"]
            goal = {"x": s["x"] + 2.0 * math.cos(s["yaw_rad"]),
                    "y": s["y"] + 2.0 * math.sin(s["yaw_rad"])}
            done_id = c.post(f"{base}/missions", json={"goals": [goal], "options": opts}).json()["id"]
            done = _wait(c, f"{base}/missions/{done_id}",
                         lambda m: m["status"] not in ("queued", "running"), 240)
            assert done["status"] == "completed", done
            run_id = c.post(f"{base}/missions", json={"goals": site["goals"][:1],
                                                      "options": opts}).json()["id"]
            _wait(c, f"{base}/missions/{run_id}",
                  lambda m: ((m.get("telemetry") or {}).get("distance_m") or 0) > 0.1, 240)
            # A second server on the same database refuses to start, and changes nothing.
            second = subprocess.run(
                [sys.executable, "-m", "server.cli.main", "serve", "--port", str(_free_port()),
                 "--no-console", "--no-prebuild"], cwd=tmp_path, env=env, capture_output=True,
                text=True, timeout=120)
            assert second.returncode == 2, second.stdout + second.stderr
            assert "another rover server" in second.stderr and "ROVER_DB_PATH" in second.stderr
            seen = c.get(f"{base}/missions/{run_id}").json()
            assert seen["status"] == "running"
            seen_t = seen["telemetry"]["t_s"]
            time.sleep(1.05)  # what arrived by now must survive the kill (<= 1 s is lost)
    finally:
        proc.kill()  # kill -9, no graceful shutdown: the server dies mid-mission
        proc.wait(30)

    monkeypatch.delenv("ROVER_API_TOKEN", raising=False)
    settings = Settings(db_path=db, site_size_m=SITE_SIZE_M, allowed_hosts=["testserver"],
                        _env_file=None)  # type: ignore[call-arg]
    with TestClient(create_app(settings)) as client:
        rows = {m["id"]: m for m in client.get("/api/v1/missions").json()}
        assert rows[done_id]["status"] == "completed"
        assert rows[done_id]["metrics"] == done["metrics"] and rows[done_id]["has_report"]
        assert client.get(f"/api/v1/missions/{done_id}/report").json()["status"] == "completed"
        run = rows[run_id]
        assert run["status"] == "interrupted"
        assert "server stopped" in run["detail"] and "partial record" in run["detail"]
        assert run["metrics"]["distance_m"] > 0.1 and run["metrics"]["sim_s"] >= seen_t
        kinds = [e["kind"] for e in client.get(f"/api/v1/missions/{run_id}/events").json()]
        assert kinds[:2] == ["created", "running"] and kinds[-1] == "interrupted", kinds
        track = client.get(f"/api/v1/missions/{run_id}/track").json()
        assert len(track) >= 2 and max(p["t_s"] for p in track) >= seen_t
        assert [p["t_s"] for p in track] == sorted(p["t_s"] for p in track)
        assert client.get("/api/v1/health").json()["rover"] == "idle"
