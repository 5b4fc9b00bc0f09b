"""The console's gate on a real viser server: Host and Origin checks, the login URL and
cookie, roles (a viewer sees but cannot command), and a taken port that fails loudly."""

from __future__ import annotations

import contextlib
import socket
import time
from collections.abc import Iterator
from typing import Any

import httpx
import msgspec
import pytest
import viser
from fastapi.testclient import TestClient
from websockets.exceptions import InvalidStatus
from websockets.sync.client import ClientConnection, connect

from server.api.app import create_app
from server.api.security import SESSION_COOKIE, session_value
from server.api.settings import Settings
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.console import Console
from server.console._auth import ConsolePortTaken, start_gated_server
from tests.console.conftest import free_port

TOKEN = "console-token-81c"
PROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture
def console(console_settings: Settings) -> Iterator[Console]:
    s = Settings.model_validate({**console_settings.model_dump(), "api_token": TOKEN})
    with TestClient(create_app(s)) as client:
        c = Console(client.app.state.manager, DEFAULT_SPEC, port=free_port())  # type: ignore[attr-defined]
        try:
            yield c
        finally:
            c.stop()


def _ws(console: Console, **headers: str) -> ClientConnection:
    url = f"ws://127.0.0.1:{console.server.get_port()}/"
    return connect(url, subprotocols=[PROTOCOL], additional_headers=headers,  # type: ignore[list-item]
                   open_timeout=10)


def _send_gui_update(ws: ClientConnection, handle: Any, value: Any) -> None:
    ws.send(msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": handle._impl.uuid,
                                    "updates": {"value": value}}))


def _drain(ws: ClientConnection, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        with contextlib.suppress(TimeoutError):
            ws.recv(timeout=0.1)


def test_another_origin_cannot_open_the_console(console: Console) -> None:
    with pytest.raises(InvalidStatus) as e:
        _ws(console, Origin="http://evil.example")
    assert e.value.response.status_code == 403
    with pytest.raises(InvalidStatus) as e:
        _ws(console, Origin=f"http://127.0.0.1:{free_port()}")  # another local page
    assert e.value.response.status_code == 403
    port = console.server.get_port()
    r = httpx.get(f"http://127.0.0.1:{port}/", headers={"host": "evil.example"})
    assert r.status_code == 400  # DNS rebinding
    with _ws(console, Origin=f"http://127.0.0.1:{port}") as ws:  # its own page
        _drain(ws, 0.3)


def test_login_url_sets_the_session_cookie(console: Console) -> None:
    base = f"http://127.0.0.1:{console.server.get_port()}/"
    assert httpx.get(base + "?token=wrong").status_code == 401
    r = httpx.get(base + f"?token={TOKEN}")
    assert r.status_code == 303 and r.headers["location"] == "/"
    assert f"{SESSION_COOKIE}={session_value(TOKEN)}" in r.headers["set-cookie"]
    assert "SameSite=Strict" in r.headers["set-cookie"]
    assert httpx.get(base).status_code == 200  # the page itself is served to anyone


def test_viewer_sees_but_cannot_command(console: Console) -> None:
    panel, gate = console.panel, console.gate
    assert panel.planner.value == "abitstar"
    with _ws(console) as viewer:  # no cookie: read-only
        _drain(viewer, 0.5)  # it receives the scene (sees)
        _send_gui_update(viewer, panel.planner, "rrtconnect")
        _send_gui_update(viewer, panel.execute_button, True)
        _drain(viewer, 0.5)
        assert panel.planner.value == "abitstar"
        assert gate.dropped >= 2
        assert console.manager.snapshot().running_id is None
        assert list(gate.roles.values()) == ["viewer"]
    cookie = f"{SESSION_COOKIE}={session_value(TOKEN)}"
    with _ws(console, Cookie=cookie) as operator:
        _drain(operator, 0.3)
        _send_gui_update(operator, panel.planner, "rrtconnect")
        end = time.monotonic() + 5
        while panel.planner.value != "rrtconnect" and time.monotonic() < end:
            _drain(operator, 0.1)
        assert panel.planner.value == "rrtconnect"
        assert "operator" in gate.roles.values()


def test_viewer_logs_in_with_the_token_field(console: Console) -> None:
    gate = console.gate
    with _ws(console) as viewer:
        _drain(viewer, 0.5)
        (cid,) = gate.roles
        assert not gate.is_operator(cid)
        assert not gate.log_in(cid, "nope") and not gate.is_operator(cid)
        assert gate.log_in(cid, TOKEN) and gate.is_operator(cid)


def test_share_url_is_refused_even_to_the_operator(console: Console) -> None:
    with _ws(console, Cookie=f"{SESSION_COOKIE}={session_value(TOKEN)}") as ws:
        _drain(ws, 0.3)
        before = console.gate.dropped
        ws.send(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))
        _drain(ws, 0.3)
        assert console.gate.dropped == before + 1


def test_a_taken_console_port_fails_loudly(console: Console) -> None:
    from server.console._auth import ConsoleGate

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        gate = ConsoleGate(None, frozenset({"127.0.0.1"}))
        with pytest.raises(ConsolePortTaken, match=f"{port} is taken"):
            start_gated_server(gate, "127.0.0.1", port)
