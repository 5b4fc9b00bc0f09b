"""Settings: env prefix, closed defaults, the loopback-or-token rule."""

from __future__ import annotations

import pytest

from server.api.settings import Settings, check_bind, is_loopback
from server.autonomy.errors import InvalidInput


def test_env_prefix_and_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    for var in ("ROVER_API_TOKEN", "ROVER_HOST", "ROVER_PORT", "ROVER_SITE"):
        monkeypatch.delenv(var, raising=False)
    s = Settings(_env_file=None)  # type: ignore[call-arg]
    assert s.host == "127.0.0.1" and s.port == 8000 and s.console_port == 8080
    assert s.cors_origins == [] and s.token is None
    monkeypatch.setenv("ROVER_PORT", "9123")
    monkeypatch.setenv("ROVER_SITE", "3")
    monkeypatch.setenv("ROVER_API_TOKEN", "abc")
    s = Settings(_env_file=None)  # type: ignore[call-arg]
    assert (s.port, s.site, s.token) == (9123, 3, "abc")
    assert "abc" not in repr(s)  # the token is a secret


def test_blank_token_means_no_token() -> None:
    assert Settings(api_token="  ", _env_file=None).token is None  # type: ignore[call-arg]


def test_plan_time_range_must_be_ordered() -> None:
    with pytest.raises(ValueError, match="plan_time_min_s"):
        Settings(plan_time_min_s=5.0, plan_time_max_s=1.0, _env_file=None)  # type: ignore[call-arg]


@pytest.mark.parametrize("host,loop", [("127.0.0.1", True), ("127.3.0.1", True), ("::1", True),
                                       ("localhost", True), ("0.0.0.0", False),
                                       ("192.168.1.4", False), ("example.org", False)])
def test_is_loopback(host: str, loop: bool) -> None:
    assert is_loopback(host) is loop


def test_refuses_public_bind_without_token() -> None:
    s = Settings(host="0.0.0.0", _env_file=None)  # type: ignore[call-arg]
    with pytest.raises(InvalidInput, match="ROVER_API_TOKEN"):
        check_bind(s)
    check_bind(Settings(host="0.0.0.0", api_token="t", _env_file=None))  # type: ignore[call-arg]
    check_bind(Settings(_env_file=None))  # type: ignore[call-arg]
