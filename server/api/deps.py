"""FastAPI dependencies: typed aliases for the settings, store and manager, and the token check.

Everything hangs off ``app.state`` (set by :func:`server.api.app.create_app`), so two apps
in one process (tests: before and after a restart) never share state.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.api.errors import TooManyRequests, Unauthorized
from server.api.mission_manager import MissionManager
from server.api.security import RateLimiter, has_credentials, token_matches
from server.api.settings import Settings
from server.api.site_maps import SiteMaps
from server.api.store import Store


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def get_store(request: Request) -> Store:
    store: Store = request.app.state.store
    return store


def get_manager(request: Request) -> MissionManager:
    manager: MissionManager = request.app.state.manager
    return manager


def get_site_maps(request: Request) -> SiteMaps:
    site_maps: SiteMaps = request.app.state.manager.site_maps
    return site_maps


SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[Store, Depends(get_store)]
ManagerDep = Annotated[MissionManager, Depends(get_manager)]
SiteMapsDep = Annotated[SiteMaps, Depends(get_site_maps)]

_bearer = HTTPBearer(auto_error=False, description="ROVER_API_TOKEN, when the server has one")


def require_token(
    settings: SettingsDep,
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Reject a mutating call without the server's token (when one is configured).

    The token comes as ``Authorization: Bearer <token>`` or as the session cookie set by the
    login URL (``/?token=<token>``; see :mod:`server.api.security`).
    """
    token = settings.token
    if token is None:
        return
    if credentials is None:
        if has_credentials(token, cookie_header=request.headers.get("cookie")):
            return
        raise Unauthorized("this server requires a token for changes: send "
                           "'Authorization: Bearer <ROVER_API_TOKEN>' (or log in with the "
                           "URL 'rover serve' prints)")
    if not token_matches(credentials.credentials, token):
        raise Unauthorized("the bearer token is wrong; use the server's ROVER_API_TOKEN")


def rate_limited(request: Request) -> None:
    """Reject an expensive read beyond ``ROVER_RATE_LIMIT_PER_MIN`` per client address."""
    limiter: RateLimiter = request.app.state.rate_limiter
    key = request.client.host if request.client is not None else "?"
    wait_s = limiter.retry_after(key)
    if wait_s is not None:
        raise TooManyRequests(f"too many expensive requests from {key}: at most "
                              f"{limiter.per_min} a minute (ROVER_RATE_LIMIT_PER_MIN); retry "
                              f"in {wait_s:.0f} s", retry_after_s=wait_s)


AuthDep = Depends(require_token)
RateLimitDep = Depends(rate_limited)
