"""``rover serve``: the REST API and the viser console on one MissionManager.

Binds 127.0.0.1 by default; any other address needs ``ROVER_API_TOKEN`` (the server refuses
otherwise). Without a configured token one is generated at start and the login URLs are
printed (as Jupyter does). The console is started through ``server.console.start_console(manager, spec,
host, port)`` when that module provides it; without it the API runs alone (logged).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import secrets
import sys
from typing import Any
from urllib.parse import quote

from pydantic import SecretStr

from server.api.settings import Settings, check_bind
from server.autonomy.rover_spec import DEFAULT_SPEC

log = logging.getLogger("rover.serve")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="serve the REST API and the 3D console")
    add_serve_arguments(p)
    p.set_defaults(func=_run)


def add_serve_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=None, help="bind address (default 127.0.0.1, ROVER_HOST)")
    p.add_argument("--port", type=int, default=None, help="API port (default 8000, ROVER_PORT)")
    p.add_argument("--console-port", type=int, default=None,
                   help="console port (default 8080, ROVER_CONSOLE_PORT)")
    p.add_argument("--site", type=int, default=None, help="site of the rover (default 1)")
    p.add_argument("--no-console", action="store_true", help="serve the API only")
    p.add_argument("--no-prebuild", action="store_true",
                   help="do not build/load the site map before serving")


def settings_from_args(args: argparse.Namespace) -> Any:
    """Settings from the environment / .env, overridden by the command-line flags."""
    overrides = {k: v for k, v in (("host", args.host), ("port", args.port),
                                   ("console_port", args.console_port), ("site", args.site))
                 if v is not None}
    return Settings(**overrides)


def start_console(manager: Any, host: str, port: int) -> Any | None:
    """Start the viser console if ``server.console.start_console`` exists; else None."""
    try:
        module = importlib.import_module("server.console")
    except ImportError as exc:
        log.warning("console not available (%s); serving the API only", exc)
        return None
    start = getattr(module, "start_console", None)
    if start is None:
        log.warning("server.console has no start_console yet; serving the API only")
        return None
    return start(manager, DEFAULT_SPEC, host, port)


def urls(host: str, port: int, console_port: int | None,
         token: str | None = None) -> dict[str, str]:
    """The URLs to print; with a token, the login URLs (``?token=``) of the docs and console."""
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    login = "" if token is None else f"?token={quote(token)}"
    out = {"api": f"http://{shown}:{port}/", "docs": f"http://{shown}:{port}/docs{login}"}
    if console_port is not None:
        out["console"] = f"http://{shown}:{console_port}/{login}"
    return out


def ensure_token(settings: Any) -> tuple[Any, bool]:
    """(settings with a token, whether it was generated): as Jupyter, make one at start.

    Without ``ROVER_API_TOKEN`` a fresh random token is made (unless ROVER_GENERATE_TOKEN is
    false); it is printed in the login URLs and lives as long as the process.
    """
    if settings.token is not None or not settings.generate_token:
        return settings, False
    return settings.model_copy(update={"api_token": SecretStr(secrets.token_urlsafe(24))}), True


def serve(args: argparse.Namespace, banner: str = "rover serve") -> int:
    """Build the app, prebuild the site map, start the console, run uvicorn until stopped."""
    # the web stack (uvicorn, fastapi) loads only when serving
    import uvicorn

    from server.api.app import create_app

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    settings = settings_from_args(args)
    check_bind(settings)  # a public bind needs a configured token, not a generated one
    settings, generated = ensure_token(settings)
    app = create_app(settings)
    manager = app.state.manager
    manager.site_maps.check_site_id(settings.site)
    if not args.no_prebuild:
        log.info("loading (or building) the map of site %d ...", settings.site)
        manager.site_maps.ensure_map(settings.site)
    console = None if args.no_console else start_console(manager, settings.host,
                                                         settings.console_port)
    console_port = None if console is None else settings.console_port
    if console is not None:
        manager.console_url = urls(settings.host, settings.port, console_port)["console"]
    print(f"{banner}: site {settings.site}", flush=True)
    if generated:
        print("  no ROVER_API_TOKEN: generated one for this run; log in with these URLs",
              flush=True)
    elif settings.token is None:
        print("  no token (ROVER_GENERATE_TOKEN=false): anyone on this machine may command",
              flush=True)
    for name, url in urls(settings.host, settings.port, console_port, settings.token).items():
        print(f"  {name:8s} {url}", flush=True)
    server = uvicorn.Server(uvicorn.Config(
        app, host=settings.host, port=settings.port, log_level="info", ws="websockets",
        timeout_graceful_shutdown=max(1, int(settings.shutdown_grace_s))))
    try:
        server.run()
    except KeyboardInterrupt:  # uvicorn re-raises Ctrl-C after its graceful shutdown
        log.info("stopped")
    finally:
        if console is not None:
            console.stop()
    sys.stdout.flush()
    return 0


def _run(args: argparse.Namespace) -> int:
    return serve(args)
