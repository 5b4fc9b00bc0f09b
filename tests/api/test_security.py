"""Access control of the REST app: Host allowlist, no simple cross-site POST, login URL,
roles (a viewer reads, only the operator commands), websocket gate, rate limit, no leaks."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.api.app import create_app
from server.api.security import (
    SESSION_COOKIE,
    RateLimiter,
    host_allowed,
    host_name,
    origin_allowed,
    session_value,
)
from server.api.settings import Settings
from tests.api.conftest import TOKEN

HOSTS = frozenset({"localhost", "127.0.0.1", "::1", "rover.lab"})


@pytest.mark.parametrize("header,name", [("localhost:8000", "localhost"), ("[::1]:8000", "::1"),
                                         ("Rover.Lab", "rover.lab"), ("::1", "::1")])
def test_host_name(header: str, name: str) -> None:
    assert host_name(header) == name


def test_host_and_origin_rules() -> None:
    assert host_allowed("127.0.0.1:8000", HOSTS) and host_allowed("127.9.9.9:1", HOSTS)
    assert host_allowed("rover.lab:8080", HOSTS)
    assert not host_allowed("evil.example:8000", HOSTS) and not host_allowed(None, HOSTS)
    assert origin_allowed(None, "127.0.0.1:8000")  # not a browser
    assert origin_allowed("http://127.0.0.1:8000", "127.0.0.1:8000")
    assert not origin_allowed("http://evil.example", "127.0.0.1:8000")
    assert not origin_allowed("http://127.0.0.1:9999", "127.0.0.1:8000")  # another local app
    assert origin_allowed("https://ops.lab", "127.0.0.1:8000", ["https://ops.lab"])


def test_rate_limiter_window() -> None:
    now = [0.0]
    rl = RateLimiter(2, clock=lambda: now[0])
    assert rl.retry_after("a") is None and rl.retry_after("a") is None
    assert rl.retry_after("a") == pytest.approx(60.0)
    assert rl.retry_after("b") is None  # per client
    now[0] = 30.0
    assert rl.retry_after("a") == pytest.approx(30.0)
    now[0] = 60.0
    assert rl.retry_after("a") is None


def test_dns_rebinding_host_is_refused(client: TestClient) -> None:
    r = client.get("/api/v1/health", headers={"host": "evil.example:8000"})
    assert r.status_code == 400 and "ROVER_ALLOWED_HOSTS" in r.json()["detail"]
    assert client.get("/api/v1/health", headers={"host": "127.0.0.1:8000"}).status_code == 200
    assert client.get("/api/v1/health", headers={"host": "localhost"}).status_code == 200


@pytest.mark.parametrize("path", ["/api/v1/goals/execute", "/api/v1/goals/plan",
                                  "/api/v1/missions/1/cancel", "/api/v1/sites/1/map"])
def test_simple_cross_site_posts_are_refused(client: TestClient, path: str) -> None:
    """A no-cors fetch or a form can send a bodyless or text/plain POST: none reaches a route."""
    for headers in ({}, {"content-type": "text/plain"},
                    {"content-type": "application/x-www-form-urlencoded"}):
        r = client.post(path, headers=headers, content=b"")
        assert r.status_code == 415, (path, headers, r.text)
        assert "application/json" in r.json()["detail"]


def test_custom_header_or_json_reaches_the_route(client: TestClient) -> None:
    r = client.post("/api/v1/missions/42/cancel", headers={"X-Rover-Client": "cli"})
    assert r.status_code == 404
    assert client.post("/api/v1/missions/42/cancel", json={}).status_code == 404


def test_viewer_reads_but_cannot_command(token_client: TestClient) -> None:
    c = token_client
    for path in ("/api/v1/health", "/api/v1/goals", "/api/v1/missions", "/api/v1/goals/state"):
        assert c.get(path).status_code == 200, path
    for path in ("/api/v1/goals/execute", "/api/v1/goals/plan", "/api/v1/missions/1/cancel"):
        assert c.post(path, json={}).status_code == 401, path
    assert c.delete("/api/v1/goals").status_code == 401


def test_login_url_sets_a_session_cookie_for_the_operator(token_client: TestClient) -> None:
    c = token_client
    r = c.get("/?token=wrong", follow_redirects=False)
    assert r.status_code == 401 and "wrong" in r.json()["detail"]
    assert SESSION_COOKIE not in c.cookies
    r = c.get(f"/docs?token={TOKEN}", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/docs"
    cookie = r.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie and TOKEN not in cookie
    assert c.cookies[SESSION_COOKIE] == session_value(TOKEN)
    assert c.delete("/api/v1/goals").status_code == 200  # the cookie is the operator's
    c.cookies.set(SESSION_COOKIE, "forged")
    assert c.delete("/api/v1/goals").status_code == 401


@pytest.fixture
def ws_client(settings: Settings) -> Iterator[TestClient]:
    s = Settings.model_validate({**settings.model_dump(), "api_token": TOKEN,
                                 "max_ws_clients": 1})
    with TestClient(create_app(s)) as c:
        yield c


def test_telemetry_websocket_needs_the_token(ws_client: TestClient) -> None:
    for url in ("/api/v1/telemetry", "/api/v1/telemetry?token=wrong"):
        with pytest.raises(WebSocketDisconnect), ws_client.websocket_connect(url) as ws:
            ws.receive_json()
    with ws_client.websocket_connect(f"/api/v1/telemetry?token={TOKEN}"):
        assert ws_client.app.state.ws_slots.open == 1  # type: ignore[attr-defined]


def test_another_origin_can_neither_read_nor_drive(ws_client: TestClient) -> None:
    """A page of another origin: its websocket is refused, its POSTs never reach a route."""
    evil = {"origin": "http://evil.example"}
    for path in ("/api/v1/telemetry", "/api/v1/missions/1/telemetry"):
        with pytest.raises(WebSocketDisconnect) as e, \
                ws_client.websocket_connect(f"{path}?token={TOKEN}", headers=evil) as ws:
            ws.receive_json()
        assert e.value.code == 1008
    r = ws_client.post("/api/v1/goals/execute", headers={**evil, "content-type": "text/plain"})
    assert r.status_code == 415
    with ws_client.websocket_connect(f"/api/v1/telemetry?token={TOKEN}",
                                     headers={"origin": "http://testserver"}):
        pass


def test_websocket_cap_and_disconnect_detection(ws_client: TestClient) -> None:
    slots = ws_client.app.state.ws_slots  # type: ignore[attr-defined]
    with ws_client.websocket_connect(f"/api/v1/telemetry?token={TOKEN}"):
        with pytest.raises(WebSocketDisconnect) as e, \
                ws_client.websocket_connect(f"/api/v1/telemetry?token={TOKEN}") as ws2:
            ws2.receive_json()
        assert e.value.code == 1013
    # the idle stream saw the disconnect and gave its slot back: a new client gets in
    for _ in range(3):
        with ws_client.websocket_connect(f"/api/v1/telemetry?token={TOKEN}"):
            assert slots.open == 1
    assert slots.open == 0


def test_expensive_reads_are_rate_limited(settings: Settings) -> None:
    s = Settings.model_validate({**settings.model_dump(), "rate_limit_per_min": 2})
    with TestClient(create_app(s)) as c:
        assert c.get("/api/v1/sites/1/mission").status_code == 200
        assert c.get("/api/v1/sites/1/mission").status_code == 200
        r = c.get("/api/v1/sites/1/mission")
        assert r.status_code == 429 and int(r.headers["retry-after"]) >= 1
        assert "ROVER_RATE_LIMIT_PER_MIN" in r.json()["detail"]
        assert c.get("/api/v1/health").status_code == 200  # cheap reads are not limited


def test_elevation_never_builds_and_is_cached(client: TestClient,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    r = client.get("/api/v1/sites/2/map/elevation", params={"resolution_m": 1.0})
    assert r.status_code == 503 and "POST /api/v1/sites/2/map" in r.json()["detail"]
    assert client.get("/api/v1/sites/2/map").json()["state"] == "absent"
    assert client.post("/api/v1/sites/1/map", json={}).status_code == 200
    worker = client.app.state.manager.site_maps.worker  # type: ignore[attr-defined]
    calls = []
    real = worker.ask
    monkeypatch.setattr(worker, "ask", lambda req: calls.append(req.kind) or real(req))
    first = client.get("/api/v1/sites/1/map/elevation", params={"resolution_m": 1.0}).json()
    again = client.get("/api/v1/sites/1/map/elevation", params={"resolution_m": 1.0}).json()
    assert first == again and calls == ["elevation"] and first["nx"] == 13


def test_map_metadata_shows_no_server_paths(client: TestClient) -> None:
    meta = client.post("/api/v1/sites/1/map", json={}).json()
    assert meta["state"] == "ready"
    text = client.get("/api/v1/sites/1/map").text
    assert '"/' not in text and '"~' not in text, text[:400]
    assert meta["metadata"].get("cache_dir", "").count("/") == 0


def test_missions_serve_no_traceback_and_no_paths(client: TestClient) -> None:
    store = client.app.state.store  # type: ignore[attr-defined]
    mid = store.create_mission(1, {"site_id": 1})
    store.finish_mission(mid, "error", "ValueError: bad value in /srv/rover/maps/x.npz\n"
                         "Traceback (most recent call last):\n  File \"/srv/rover/m.py\", "
                         "line 3, in run\nValueError: bad value", {}, [], [], None)
    for body in (client.get(f"/api/v1/missions/{mid}").json(),
                 client.get("/api/v1/missions").json()[0]):
        assert body["detail"] == "ValueError: bad value in .../x.npz"


def test_a_crash_in_the_mission_process_is_logged_not_served(
        caplog: pytest.LogCaptureFixture) -> None:
    """The mission's error message has no traceback; the traceback goes to the log."""
    from server.api.mission_worker import MissionRun

    run = MissionRun({"site_id": 1, "no_such_field": 1}, wall_limit_s=60.0,  # config raises
                     stop_grace_s=5.0)
    run.start()
    with caplog.at_level("DEBUG"):
        msgs = list(run.messages())
    run.join(30)
    assert [k for k, _ in msgs] == ["error"], msgs
    assert msgs[0][1].startswith("TypeError:") and "Traceback" not in msgs[0][1]
    assert "Traceback" in caplog.text


def test_huge_ids_are_422_not_500(client: TestClient) -> None:
    """Found by the fuzzer: an id past 2**63-1 overflowed SQLite into a 500."""
    for path in ("/api/v1/plans/9223372036854775808", "/api/v1/missions/9223372036854775808"):
        r = client.get(path)
        assert r.status_code == 422 and "out of range" in r.json()["detail"], path
