"""Console fixtures: a real app/manager on a small site, and free loopback ports."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.api.app import create_app
from server.api.settings import Settings

SITE_SIZE_M = 16.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def console_settings(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Settings:
    for var in ("ROVER_API_TOKEN", "ROVER_HOST", "ROVER_SITE", "ROVER_DB_PATH"):
        monkeypatch.delenv(var, raising=False)
    return Settings(db_path=tmp_path / "rover.sqlite3", site_size_m=SITE_SIZE_M, max_goals=4,
                    plan_time_min_s=0.2, plan_time_max_s=10.0, allowed_hosts=["testserver"],
                    _env_file=None)  # type: ignore[call-arg]


@pytest.fixture
def manager(console_settings: Settings) -> Iterator[object]:
    with TestClient(create_app(console_settings)) as client:
        yield client.app.state.manager  # type: ignore[attr-defined]
