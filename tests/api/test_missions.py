"""Missions through the real app: drive to completion, cancel mid-drive, 409, queue, websocket.

Small site (12 m), ground-truth localization and short legs keep these within the budget;
the simulator, map, planner and navigator are the real ones.
"""

from __future__ import annotations

import time
from typing import Any

from fastapi.testclient import TestClient

from tests.api.test_plans import LEG_M, short_goal


def wait_status(client: TestClient, mid: int, done: set[str], timeout_s: float) -> dict[str, Any]:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = client.get(f"/api/v1/missions/{mid}").json()
        if m["status"] in done:
            return dict(m)
        time.sleep(0.2)
    raise AssertionError(f"mission {mid} not in {done} after {timeout_s} s: {m}")


def wait_driving(client: TestClient, mid: int, min_distance_m: float, timeout_s: float) -> dict[str, Any]:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = client.get(f"/api/v1/missions/{mid}").json()
        tel = m.get("telemetry") or {}
        if (tel.get("distance_m") or 0.0) >= min_distance_m:
            return dict(m)
        assert m["status"] in ("queued", "running"), m
        time.sleep(0.2)
    raise AssertionError(f"mission {mid} did not drive {min_distance_m} m in {timeout_s} s")


def test_execute_to_completion_with_telemetry(client: TestClient) -> None:
    _, goal = short_goal(client)
    r = client.post("/api/v1/missions", json={
        "goals": [goal], "options": {"localizer": "truth", "plan_time_s": 1.0}})
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    assert r.json()["status"] in ("queued", "running")
    messages = []
    with client.websocket_connect(f"/api/v1/missions/{mid}/telemetry") as ws:
        while True:
            msg = ws.receive_json()
            messages.append(msg)
            if msg["type"] == "end":
                break
    tel = [m["telemetry"] for m in messages if m["type"] == "telemetry"]
    assert len(tel) >= 2 and messages[-1]["status"] == "completed"
    assert tel[-1]["distance_m"] > tel[0]["distance_m"]
    m = client.get(f"/api/v1/missions/{mid}").json()
    assert m["status"] == "completed", m["detail"]
    assert m["metrics"]["distance_m"] >= LEG_M * 0.8
    assert m["metrics"]["failures"] == 0
    report = client.get(m["report_url"]).json()
    assert report["status"] == "completed" and len(report["track"]) > 10 and report["plans"]
    kinds = [e["kind"] for e in client.get(f"/api/v1/missions/{mid}/events").json()]
    assert kinds[0] == "created" and "running" in kinds and kinds[-1] == "completed"
    assert client.get("/api/v1/missions").json()[0]["id"] == mid


def test_cancel_mid_drive_409_and_queue(client: TestClient) -> None:
    m = client.get("/api/v1/sites/1/mission").json()
    opts = {"localizer": "truth", "plan_time_s": 1.0}
    r = client.post("/api/v1/missions", json={"goals": m["goals"][:1], "options": opts})
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    wait_driving(client, mid, 0.2, 240)
    busy = client.post("/api/v1/missions", json={"goals": m["goals"][:1]})
    assert busy.status_code == 409
    assert f"busy with mission {mid}" in busy.json()["detail"]
    assert "enqueue" in busy.json()["detail"]
    assert client.get("/api/v1/health").json()["rover"] == "busy"
    queued = client.post("/api/v1/missions", json={"goals": m["goals"][:1], "options": opts,
                                                   "enqueue": True})
    assert queued.status_code == 201 and queued.json()["status"] == "queued"
    qid = queued.json()["id"]
    assert client.get("/api/v1/health").json()["queued_missions"] == 1
    assert client.post(f"/api/v1/missions/{qid}/cancel", json={}).json()["status"] == "cancelled"
    r = client.post(f"/api/v1/missions/{mid}/cancel", json={})
    assert r.status_code == 202
    done = wait_status(client, mid, {"cancelled", "completed", "failed", "error"}, 60)
    assert done["status"] == "cancelled", done
    assert 0.1 < done["metrics"]["distance_m"] < 5.0
    assert client.post(f"/api/v1/missions/{mid}/cancel", json={}).status_code == 409
    assert client.get("/api/v1/health").json()["rover"] == "idle"
    assert client.get(f"/api/v1/missions/{qid}").json()["started_s"] is None
