"""API-level errors (HTTP status, message) and the handlers that turn errors into JSON.

Engine errors (:class:`server.autonomy.errors.EuropaNavError`) are a client's fault by
contract (bad goal, off-map, cannot settle, ...) and become 422 with the engine's message.
"""

from __future__ import annotations

import math
import re
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from server.autonomy.errors import EuropaNavError

_ABS_PATH = re.compile(r"(?<![\w.:/~-])/(?!api/)(?:[^\s'\"/:,;()]+/)+([^\s'\"/:,;()]*)")


def redact_paths(text: str) -> str:
    """``text`` with absolute file paths cut to their last part (``.../name``).

    Responses never show where the server keeps its files. API routes (``/api/...``) stay.
    """
    return _ABS_PATH.sub(lambda m: f".../{m.group(1)}", text)


class ApiError(Exception):
    """An error with an HTTP status; ``str(self)`` is the message shown to the client."""

    status_code = 400


class NotFound(ApiError):
    status_code = 404


class Conflict(ApiError):
    """The request clashes with the server's state (e.g. the rover is busy)."""

    status_code = 409


class Unavailable(ApiError):
    """A resource is not ready yet (map still building) or a worker died; retry later."""

    status_code = 503


class Unauthorized(ApiError):
    status_code = 401


class TooManyRequests(ApiError):
    """A rate limit was hit; ``retry_after_s`` says when to come back."""

    status_code = 429

    def __init__(self, message: str, retry_after_s: float = 60.0) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


def error_detail(exc: BaseException) -> tuple[int, str]:
    """The HTTP status and the message a client is shown for ``exc``: REST's ``detail``, and
    the console's status line, so a click and a request that fail alike read alike.

    ApiError: its own status and message; an engine error (a client's fault by contract):
    422 and ``"<TypeName>: <message>"``; anything else: 500 and its type and message.
    Absolute file paths are cut to their last part.
    """
    if isinstance(exc, ApiError):
        return exc.status_code, redact_paths(str(exc))
    if isinstance(exc, EuropaNavError):
        return 422, redact_paths(f"{type(exc).__name__}: {exc}")
    return 500, redact_paths(f"{type(exc).__name__}: {exc}")


def install_error_handlers(app: FastAPI) -> None:
    """Map ApiError and engine errors to ``{"detail": message}`` JSON responses."""

    async def _api_error(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, ApiError)
        headers = {"WWW-Authenticate": "Bearer"} if isinstance(exc, Unauthorized) else None
        if isinstance(exc, TooManyRequests):
            headers = {"Retry-After": str(max(1, math.ceil(exc.retry_after_s)))}
        status, detail = error_detail(exc)
        return JSONResponse({"detail": detail}, status_code=status, headers=headers)

    async def _engine_error(_: Request, exc: Exception) -> JSONResponse:
        status, detail = error_detail(exc)
        return JSONResponse({"detail": detail}, status_code=status)

    async def _validation_error(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, RequestValidationError)
        return JSONResponse(validation_body(exc.errors()), status_code=422)

    async def _overflow(_: Request, exc: Exception) -> JSONResponse:
        # e.g. an id past 2**63-1 reaching SQLite: the request's number is out of range
        return JSONResponse({"detail": "a number in the request is out of range (ids and "
                             "counts must fit in 64 bits)"}, status_code=422)

    app.add_exception_handler(ApiError, _api_error)
    app.add_exception_handler(OverflowError, _overflow)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(EuropaNavError, _engine_error)


def validation_body(errors: Any) -> dict[str, Any]:
    """A 422 body naming each bad field: ``{"detail": "...", "errors": [{loc, msg, type}]}``.

    The offending input is described, never echoed raw: it may be NaN or inf, which strict
    JSON cannot carry.
    """
    items = []
    for e in errors:
        loc = ".".join(str(p) for p in e.get("loc", ()))
        msg = str(e.get("msg", "invalid"))
        if e.get("type") == "finite_number":
            msg += " (NaN and infinity are not accepted; send a finite number)"
        items.append({"loc": [str(p) for p in e.get("loc", ())], "msg": msg,
                      "type": str(e.get("type", ""))})
        items[-1]["field"] = loc
    summary = "; ".join(f"{i['field']}: {i['msg']}" for i in items) or "invalid request"
    return {"detail": f"invalid request: {summary}", "errors": items}
