"""Access control of the viser console: what viser 1.1.1 lacks, added around it.

viser has no authentication and checks no Origin. :class:`ConsoleGate` adds, on the
console's own port:

- the Host allowlist and the Origin check of :mod:`server.api.security` on every HTTP
  request and on the websocket handshake (another site's page cannot open the websocket, so
  it can neither read nor drive the rover);
- roles: with a token, **anyone who passes those checks gets a read-only view**, and only a
  browser that logged in is an *operator*. A browser logs in with the login URL
  ``http://<host>:<port>/?token=<token>`` (sets the same ``HttpOnly; SameSite=Strict``
  session cookie as the REST API; the websocket handshake carries it) or by typing the token
  into the panel's *log in* field (checked with :func:`hmac.compare_digest`);
- a gate in front of viser's message dispatch: messages from a viewer to the shared scene
  and GUI (clicks, buttons, widget edits, file uploads, share-URL requests) are dropped, so a
  viewer's browser cannot change what the operator sees or commands. The share tunnel is
  refused for everyone (it would publish the console past these checks).

The hooks: viser calls ``websockets.asyncio.server.serve`` through its ``_infra`` module; a
proxy there wraps ``process_request`` and the connection handler of the one server being
built (:func:`start_gated_server`). Without a token every connection is an operator, as before.
"""

from __future__ import annotations

import contextvars
import http
import logging
import socket
import threading
import types
import weakref
from typing import Any
from urllib.parse import parse_qsl, urlsplit

import viser
from viser.infra import _infra

from server.api.security import (
    TOKEN_QUERY,
    has_credentials,
    host_allowed,
    login_cookie,
    origin_allowed,
    token_matches,
)
from server.autonomy.errors import EuropaNavError

log = logging.getLogger(__name__)
OPERATOR, VIEWER = "operator", "viewer"
_VIEWER_ALLOWED: tuple[str, ...] = ()  # shared-scope messages a viewer may send: none
_REFUSED_FOR_ALL = ("ShareUrlRequest", "ShareUrlDisconnect")


class ConsolePortTaken(EuropaNavError):
    """The console's port is in use (viser would silently move to the next one)."""


_role: contextvars.ContextVar[str] = contextvars.ContextVar("console_role", default=VIEWER)
_pending: list[ConsoleGate] = []  # the gate of the server being built (under _build_lock)
_build_lock = threading.Lock()


class ConsoleGate:
    """Who may connect to the console, and who may command through it.

    Args:
        token: The server's token, or None (then every allowed connection is an operator).
        hosts: Host names the console answers to (:func:`server.api.security.allowed_hosts`).
        origins: Extra browser origins allowed besides the console's own.
    """

    def __init__(self, token: str | None, hosts: frozenset[str],
                 origins: tuple[str, ...] = ()) -> None:
        self.token = token
        self.hosts = hosts
        self.origins = origins
        self.roles: dict[int, str] = {}
        self._conn_roles: weakref.WeakKeyDictionary[Any, str] = weakref.WeakKeyDictionary()
        self.dropped = 0  # messages refused (viewers' commands, share requests)

    # ---- roles -----------------------------------------------------------------------------
    def is_operator(self, client_id: int) -> bool:
        return self.token is None or self.roles.get(client_id) == OPERATOR

    def log_in(self, client_id: int, given: str) -> bool:
        """Make ``client_id`` an operator if ``given`` is the token (constant-time compare)."""
        if self.token is not None and token_matches(given.strip(), self.token):
            self.roles[client_id] = OPERATOR
            return True
        return False

    def _offer_login(self, client: Any) -> None:
        """A viewer's own panel rows: what it may do, and a field to enter the token."""
        if self.is_operator(client.client_id):
            return
        note = client.gui.add_markdown("**read-only view**: you see the rover but cannot "
                                       "command it. Enter the server's token to log in.",
                                       order=-3.0)  # above the shared panel
        field = client.gui.add_text("token", initial_value="", order=-2.0)
        button = client.gui.add_button("log in", order=-1.0)

        @button.on_click
        def _(_: Any) -> None:
            if self.log_in(client.client_id, str(field.value)):
                for handle in (field, button):
                    handle.remove()
                note.content = "**operator**: logged in"
            else:
                note.content = "**read-only view**: that token is wrong"

    # ---- the websockets server hooks ----------------------------------------------------------
    def process_request(self, connection: Any, request: Any) -> Any | None:
        """Host and Origin checks, the login URL; None lets viser serve the request."""
        headers = request.headers
        host = headers.get("Host")
        if not host_allowed(host, self.hosts):
            return connection.respond(http.HTTPStatus.BAD_REQUEST,
                                      f"host {host!r} is not allowed (ROVER_ALLOWED_HOSTS)\n")
        if (headers.get("Upgrade") or "").lower() == "websocket":
            if not origin_allowed(headers.get("Origin"), host, self.origins):
                log.warning("console: refused a websocket from origin %r", headers.get("Origin"))
                return connection.respond(http.HTTPStatus.FORBIDDEN,
                                          "this origin may not open the console\n")
            operator = self.token is None or has_credentials(
                self.token, headers.get("Authorization"), headers.get("Cookie"))
            self._conn_roles[connection] = OPERATOR if operator else VIEWER
            return None
        query = parse_qsl(urlsplit(request.path).query, keep_blank_values=True)
        given = next((v for k, v in query if k == TOKEN_QUERY), None)
        if given is not None:
            if self.token is None or not token_matches(given, self.token):
                return connection.respond(http.HTTPStatus.UNAUTHORIZED,
                                          "login failed: the token is wrong\n")
            response = connection.respond(http.HTTPStatus.SEE_OTHER, "")
            response.headers["Location"] = urlsplit(request.path).path or "/"
            response.headers["Set-Cookie"] = login_cookie(self.token)
            return response
        return None

    def wrap(self, handler: Any, inner_process: Any) -> tuple[Any, Any]:
        """(connection handler, process_request) that apply this gate around viser's."""

        async def gated_handler(connection: Any) -> None:
            _role.set(self._conn_roles.pop(connection, VIEWER))
            await handler(connection)

        def gated_process(connection: Any, request: Any) -> Any | None:
            refused = self.process_request(connection, request)
            if refused is not None:
                return refused
            return None if inner_process is None else inner_process(connection, request)

        return gated_handler, gated_process

    def install(self, server: viser.ViserServer) -> None:
        """Record each client's role, gate viser's shared-scope dispatch, offer a login."""
        server.on_client_connect(self._offer_login)
        ws = server._websock_server
        ungated = ws._handle_incoming_message

        async def on_connect(conn: Any) -> None:  # runs in the handshake's context
            self.roles[conn.client_id] = _role.get()

        async def on_disconnect(conn: Any) -> None:
            self.roles.pop(conn.client_id, None)

        async def gated(client_id: Any, message: Any) -> None:
            name = type(message).__name__
            if name in _REFUSED_FOR_ALL or (not self.is_operator(client_id)
                                            and name not in _VIEWER_ALLOWED):
                self.dropped += 1
                return
            await ungated(client_id, message)

        ws.on_client_connect(on_connect)
        ws.on_client_disconnect(on_disconnect)
        ws._handle_incoming_message = gated  # type: ignore[method-assign]


def _gated_serve(real_serve: Any) -> Any:
    def serve(handler: Any, *args: Any, process_request: Any = None, **kwargs: Any) -> Any:
        if not _pending:
            return real_serve(handler, *args, process_request=process_request, **kwargs)
        handler, process_request = _pending[0].wrap(handler, process_request)
        return real_serve(handler, *args, process_request=process_request, **kwargs)

    return serve


class _Proxy(types.SimpleNamespace):
    """A module stand-in: given attributes, everything else from ``target``."""

    def __init__(self, target: Any, **overrides: Any) -> None:
        super().__init__(**overrides)
        self._target = target

    def __getattr__(self, name: str) -> Any:
        return getattr(self._target, name)


def _hook_viser() -> None:
    """Route viser's ``websockets.asyncio.server.serve`` through :func:`_gated_serve` (once)."""
    if isinstance(_infra.websockets, _Proxy):
        return
    real = _infra.websockets
    server_mod = _Proxy(real.asyncio.server, serve=_gated_serve(real.asyncio.server.serve))
    _infra.websockets = _Proxy(real, asyncio=_Proxy(real.asyncio, server=server_mod))  # type: ignore[assignment]


def check_port_free(host: str, port: int) -> None:
    """Raise :class:`ConsolePortTaken` when ``host:port`` cannot be bound."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ConsolePortTaken(
                f"the console port {host}:{port} is taken ({exc.strerror}); stop what uses it "
                "or pick another with --console-port / ROVER_CONSOLE_PORT") from exc


def start_gated_server(gate: ConsoleGate, host: str, port: int) -> viser.ViserServer:
    """A ViserServer on exactly ``host:port`` behind ``gate``.

    Raises:
        ConsolePortTaken: the port is in use (viser would have moved to another one).
    """
    _hook_viser()
    check_port_free(host, port)
    with _build_lock:
        _pending.append(gate)
        try:
            server = viser.ViserServer(host=host, port=port, verbose=False)
        finally:
            _pending.clear()
    if port != 0 and server.get_port() != port:  # lost a race for the port after the check
        server.stop()
        raise ConsolePortTaken(f"the console port {port} was taken while starting; viser "
                               f"moved to {server.get_port()}. Pick a free --console-port")
    gate.install(server)
    return server
