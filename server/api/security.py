"""Access control shared by the REST app and the console (Jupyter is the model).

- **Host allowlist** (DNS rebinding): a request's ``Host`` must name this machine
  (``localhost``, a loopback address) or one of ``ROVER_ALLOWED_HOSTS``.
- **Origin** (cross-site websockets): a browser's ``Origin`` must be the server's own
  (``scheme://<Host>``) or one of ``ROVER_CORS_ORIGINS``; requests without one (curl, scripts)
  pass. Browsers never let a page forge either header.
- **No simple cross-site POST**: a POST needs ``Content-Type: application/json``, an
  ``Authorization`` header or an ``X-Rover-Client`` header. Each of these makes a cross-site
  request "non-simple", so the browser asks first (CORS preflight) and, CORS being closed,
  never sends it.
- **The token**: ``Authorization: Bearer <token>``, or the session cookie that the login URL
  ``/?token=<token>`` sets (``HttpOnly; SameSite=Strict``: other sites' requests do not carry
  it), or ``?token=`` on a websocket URL. Compared with :func:`hmac.compare_digest`.
- **Rate limit** of expensive reads, per client address.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import json
import threading
import time
from collections import deque
from collections.abc import Iterable
from http.cookies import CookieError, SimpleCookie
from typing import Any
from urllib.parse import parse_qsl, urlencode, urlsplit

from server.api.settings import LOOPBACK_NAMES, Settings

SESSION_COOKIE = "rover_session"
TOKEN_QUERY = "token"
CLIENT_HEADER = "x-rover-client"
WILDCARD_HOSTS = ("0.0.0.0", "::", "")


def session_value(token: str) -> str:
    """The session cookie's value for ``token`` (a keyed hash: the cookie is not the token)."""
    return hmac.new(token.encode(), b"europa-nav session", hashlib.sha256).hexdigest()


def token_matches(given: str | None, token: str) -> bool:
    return given is not None and hmac.compare_digest(given.encode(), token.encode())


def login_cookie(token: str) -> str:
    """``Set-Cookie`` value of a logged-in browser (``HttpOnly; SameSite=Strict``)."""
    return f"{SESSION_COOKIE}={session_value(token)}; Path=/; HttpOnly; SameSite=Strict"


def allowed_hosts(settings: Settings) -> frozenset[str]:
    """Host names (lower case, no port) this server answers to."""
    names = set(LOOPBACK_NAMES) | {"127.0.0.1", "::1"}
    if settings.host not in WILDCARD_HOSTS:
        names.add(settings.host.lower())
    names.update(h.lower().strip("[]") for h in settings.allowed_hosts)
    return frozenset(names)


def host_name(host_header: str) -> str:
    """``example.org:8000`` -> ``example.org``; ``[::1]:8000`` -> ``::1`` (lower case)."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1:h.find("]")] if "]" in h else h[1:]
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


def host_allowed(host_header: str | None, allowed: frozenset[str]) -> bool:
    if not host_header:
        return False
    name = host_name(host_header)
    if name in allowed:
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def origin_allowed(origin: str | None, host_header: str | None,
                   extra_origins: Iterable[str] = ()) -> bool:
    """True for no Origin (not a browser), the server's own origin, or a configured one."""
    if origin is None:
        return True
    if origin in set(extra_origins):
        return True
    parts = urlsplit(origin)
    return (parts.scheme in ("http", "https") and host_header is not None
            and parts.netloc.lower() == host_header.strip().lower())


def cookie_value(cookie_header: str | None, name: str = SESSION_COOKIE) -> str | None:
    if not cookie_header:
        return None
    jar: SimpleCookie = SimpleCookie()
    try:
        jar.load(cookie_header)
    except CookieError:
        return None
    morsel = jar.get(name)
    return None if morsel is None else morsel.value


def has_credentials(token: str, authorization: str | None = None, cookie_header: str | None = None,
                    query_token: str | None = None) -> bool:
    """True when a bearer header, the session cookie or a ``?token=`` carries ``token``."""
    if (authorization and authorization.lower().startswith("bearer ")
            and token_matches(authorization[7:].strip(), token)):
        return True
    if token_matches(cookie_value(cookie_header), session_value(token)):
        return True
    return token_matches(query_token, token)


class RateLimiter:
    """At most ``per_min`` calls per key in any 60 s window (thread-safe).

    Args:
        per_min: Calls allowed per key and minute.
        clock: Monotonic clock (s); tests pass a fake one.
    """

    def __init__(self, per_min: int, clock: Any = time.monotonic) -> None:
        self.per_min = per_min
        self._clock = clock
        self._calls: dict[str, deque[float]] = {}
        self._lock = threading.Lock()

    def retry_after(self, key: str) -> float | None:
        """Record a call; None when allowed, else the seconds until one is allowed."""
        now = self._clock()
        with self._lock:
            q = self._calls.setdefault(key, deque())
            while q and now - q[0] >= 60.0:
                q.popleft()
            if len(q) >= self.per_min:
                return 60.0 - (now - q[0])
            q.append(now)
            if len(self._calls) > 10_000:  # forget idle clients
                for k in [k for k, v in self._calls.items() if not v]:
                    del self._calls[k]
            return None


def _headers(scope: dict[str, Any]) -> dict[str, str]:
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}


class SecurityMiddleware:
    """ASGI middleware: Host allowlist, Origin check on websockets, no simple POST, login URL.

    Args:
        app: The wrapped ASGI app.
        settings: Token, extra host names and origins.
    """

    def __init__(self, app: Any, settings: Settings) -> None:
        self.app = app
        self.settings = settings
        self.hosts = allowed_hosts(settings)

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        host = headers.get("host")
        problem: tuple[int, str] | None = None
        if not host_allowed(host, self.hosts):
            problem = (400, f"host {host!r} is not allowed: use a loopback address, or add the "
                       "name to ROVER_ALLOWED_HOSTS")
        elif scope["type"] == "websocket":
            if not origin_allowed(headers.get("origin"), host, self.settings.cors_origins):
                problem = (403, f"origin {headers.get('origin')!r} may not open this websocket")
        elif scope["method"] == "POST" and not self._non_simple(headers):
            problem = (415, "a POST needs 'Content-Type: application/json' (send {} for no "
                       "options) or an 'X-Rover-Client' header; this keeps cross-site forms "
                       "and no-cors requests out")
        elif scope["method"] == "GET" and _query_token(scope) is not None:
            await self._login(scope, send)
            return
        if problem is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": problem[1][:120]})
        else:
            await _send_json(send, problem[0], {"detail": problem[1]})

    @staticmethod
    def _non_simple(headers: dict[str, str]) -> bool:
        media = headers.get("content-type", "").split(";")[0].strip().lower()
        return media == "application/json" or "authorization" in headers \
            or CLIENT_HEADER in headers

    async def _login(self, scope: dict[str, Any], send: Any) -> None:
        """``GET <path>?token=<token>``: set the session cookie, redirect to ``<path>``."""
        query = parse_qsl(scope.get("query_string", b"").decode("latin-1"))
        given = _query_token(scope)
        token = self.settings.token
        if token is None or not token_matches(given, token):
            why = "this server has no token" if token is None else "the token is wrong"
            await _send_json(send, 401, {"detail": f"login failed: {why}"})
            return
        rest = urlencode([(k, v) for k, v in query if k != TOKEN_QUERY])
        location = scope.get("path", "/") + (f"?{rest}" if rest else "")
        await send({"type": "http.response.start", "status": 303,
                    "headers": [(b"location", location.encode()),
                                (b"set-cookie", login_cookie(token).encode()),
                                (b"content-length", b"0")]})
        await send({"type": "http.response.body", "body": b""})


def _query_token(scope: dict[str, Any]) -> str | None:
    query = parse_qsl(scope.get("query_string", b"").decode("latin-1"), keep_blank_values=True)
    return next((v for k, v in query if k == TOKEN_QUERY), None)


async def _send_json(send: Any, status: int, body: dict[str, Any]) -> None:
    data = json.dumps(body).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(data)).encode())]})
    await send({"type": "http.response.body", "body": data})


class WebsocketSlots:
    """A cap on open websockets (the event loop is single-threaded: a plain counter).

    Args:
        limit: Most websockets open at once.
    """

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.open = 0

    def take(self) -> bool:
        if self.open >= self.limit:
            return False
        self.open += 1
        return True

    def release(self) -> None:
        self.open = max(0, self.open - 1)
