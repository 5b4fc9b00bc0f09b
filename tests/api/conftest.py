"""Fixtures of the API tests: a real app on a small site, a temp database, shared map cache."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

warnings.filterwarnings("ignore", message=".*httpx2.*")

from fastapi.testclient import TestClient  # noqa: E402

from server.api.app import create_app  # noqa: E402
from server.api.settings import Settings  # noqa: E402

SITE_SIZE_M = 12.0
TOKEN = "test-token-4f2a"


@pytest.fixture
def settings(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Settings:
    for var in ("ROVER_API_TOKEN", "ROVER_HOST", "ROVER_SITE", "ROVER_DB_PATH"):
        monkeypatch.delenv(var, raising=False)
    return Settings(db_path=tmp_path / "rover.sqlite3", site_size_m=SITE_SIZE_M, max_goals=4, plan_time_min_s=0.2,
                    plan_time_max_s=10.0, allowed_hosts=["testserver"], _env_file=None)  # type: ignore[call-arg]


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture
def token_client(settings: Settings) -> Iterator[TestClient]:
    s = Settings.model_validate({**settings.model_dump(), "api_token": TOKEN})
    with TestClient(create_app(s)) as c:
        yield c
