"""Server settings, read from ``ROVER_*`` environment variables or a ``.env`` file.

Nothing here builds an engine or an app: a :class:`Settings` is plain data that
:func:`server.api.app.create_app` and ``rover serve`` consume.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from server.autonomy.errors import InvalidInput

_REPO_ROOT = Path(__file__).resolve().parents[2]
LOOPBACK_NAMES = frozenset({"localhost", "ip6-localhost"})


class Settings(BaseSettings):
    """Everything the API server can be configured with.

    Attributes:
        host: Address the API binds (loopback by default).
        port: API TCP port.
        console_port: TCP port of the viser console.
        site: Site the server's one simulated rover lives on (missions and plans default to it).
        site_size_m: Side of the generated site (m); tests use small sites.
        seed: Seed of the server's site and missions unless a request gives one.
        db_path: SQLite file holding missions, plans, metrics and events.
        web_dir: Folder of the static landing page served at ``/``.
        campaigns_dir: Folder of campaign outputs started through the API (one per id).
        campaigns_enabled: Whether POST /campaigns may start one (they load every core).
        api_token: When set, every mutating call needs ``Authorization: Bearer <token>``.
        cors_origins: Origins allowed by CORS; empty (closed) by default.
        max_goals: Most goals one plan or mission may have.
        plan_time_min_s, plan_time_max_s: Allowed planner time budget per request (s).
        max_queued_missions: Most missions waiting behind the running one.
        mission_stop_timeout_s: How long a mission told to stop (Cancel, its wall-clock limit,
            shutdown) may take to end before its process is killed (s).
        mission_wall_limit_s: Wall-clock seconds a mission may run, pauses excluded; then it
            is stopped and ends as an error, so a hung mission never blocks the queue.
        generate_token: When no ``api_token`` is set, ``rover serve`` makes one at start and
            prints the login URLs (as Jupyter does); false leaves a loopback server open.
        allowed_hosts: Host names accepted besides the loopback ones (DNS-rebinding guard).
        max_ws_clients: Most telemetry websockets open at once.
        rate_limit_per_min: Expensive GETs (elevation grid, site generation) per client
            address and minute.
        shutdown_grace_s: How long a stop waits for open connections (s).
        record_flush_s: Longest a telemetry sample, event or track point waits before it is
            committed to the database (s): a ``kill -9`` loses at most this much.
    """

    model_config = SettingsConfigDict(env_prefix="ROVER_", env_file=".env", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    console_port: int = Field(default=8080, ge=1, le=65535)
    site: int = 1
    site_size_m: float = Field(default=40.0, gt=0.0, allow_inf_nan=False)
    seed: int = 0
    db_path: Path = _REPO_ROOT / "data" / "rover.sqlite3"
    web_dir: Path = _REPO_ROOT / "web"
    campaigns_dir: Path = _REPO_ROOT / "data" / "campaigns"
    campaigns_enabled: bool = True
    api_token: SecretStr | None = None
    cors_origins: list[str] = Field(default_factory=list)
    max_goals: int = Field(default=10, ge=1, le=100)
    plan_time_min_s: float = Field(default=0.2, gt=0.0, allow_inf_nan=False)
    plan_time_max_s: float = Field(default=60.0, gt=0.0, allow_inf_nan=False)
    max_queued_missions: int = Field(default=8, ge=0, le=100)
    mission_stop_timeout_s: float = Field(default=20.0, gt=0.0, allow_inf_nan=False)
    mission_wall_limit_s: float = Field(default=3600.0, gt=0.0, allow_inf_nan=False)
    generate_token: bool = True
    allowed_hosts: list[str] = Field(default_factory=list)
    max_ws_clients: int = Field(default=16, ge=1, le=1000)
    rate_limit_per_min: int = Field(default=60, ge=1, le=100_000)
    shutdown_grace_s: float = Field(default=5.0, gt=0.0, le=60.0, allow_inf_nan=False)
    record_flush_s: float = Field(default=1.0, gt=0.0, le=1.0, allow_inf_nan=False)

    @field_validator("api_token")
    @classmethod
    def _blank_token_is_none(cls, v: SecretStr | None) -> SecretStr | None:
        if v is not None and not v.get_secret_value().strip():
            return None
        return v

    @model_validator(mode="after")
    def _check_plan_range(self) -> Settings:
        if self.plan_time_min_s > self.plan_time_max_s:
            raise ValueError(
                f"plan_time_min_s ({self.plan_time_min_s}) exceeds plan_time_max_s "
                f"({self.plan_time_max_s}); set ROVER_PLAN_TIME_MIN_S <= ROVER_PLAN_TIME_MAX_S"
            )
        return self

    @property
    def token(self) -> str | None:
        """The API token in clear, or None when the API is open."""
        return self.api_token.get_secret_value() if self.api_token is not None else None


def is_loopback(host: str) -> bool:
    """True when ``host`` names only this machine (127.0.0.0/8, ::1, localhost)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(settings: Settings, host: str | None = None) -> None:
    """Refuse to serve a non-loopback address without an API token.

    Raises:
        InvalidInput: ``host`` (default ``settings.host``) is not loopback and no token is set.
    """
    host = settings.host if host is None else host
    if not is_loopback(host) and settings.token is None:
        raise InvalidInput(
            f"refusing to bind {host!r} without an API token: anyone on the network could "
            "drive the rover. Set ROVER_API_TOKEN=<secret> (clients then send "
            "'Authorization: Bearer <secret>') or bind 127.0.0.1"
        )
