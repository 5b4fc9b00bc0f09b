"""Schemathesis against the app's OpenAPI schema: no generated input gives a 5xx.

Every operation gets positive (schema-valid) and negative (schema-violating) examples, on a
server without a token and on one with a token (calls then carry it, so they get past the
401 into the routes). Bounded for the test budget: ``ROVER_FUZZ_EXAMPLES`` examples per
operation and mode (default 3: a few hundred calls in CI; the recorded 1,000+ run in
docs/benchmarks.md used 12), a small site, short plan times. Missions the fuzzer manages to
start run for real (one at a time; others 409). (schemathesis' lazy pytest fixture does not
work with pytest 9, so the operations are iterated here with Hypothesis directly.)
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis.generation import GenerationMode

from server.api.app import create_app
from server.api.settings import Settings

MAX_EXAMPLES = int(os.environ.get("ROVER_FUZZ_EXAMPLES", "3"))
TOKEN = "fuzz-token-0c3"


@pytest.mark.parametrize("token", [None, TOKEN], ids=["open", "token"])
def test_no_server_errors_on_generated_input(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             token: str | None) -> None:
    monkeypatch.delenv("ROVER_API_TOKEN", raising=False)
    s = Settings(db_path=tmp_path / "db.sqlite3", site_size_m=12.0,
                 max_goals=2, plan_time_min_s=0.1, plan_time_max_s=0.5, max_queued_missions=1,
                 mission_stop_timeout_s=10.0, campaigns_enabled=False, api_token=token,
                 allowed_hosts=["testserver", "localhost"], rate_limit_per_min=100_000,
                 _env_file=None)  # type: ignore[call-arg]
    app = create_app(s)
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    failures: list[str] = []
    n_calls = 0
    try:
        for result in schema.get_all_operations():
            op = result.ok()
            for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):

                @given(case=op.as_strategy(generation_mode=mode))
                @settings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True,
                          suppress_health_check=list(HealthCheck), database=None)
                def check(case: schemathesis.Case) -> None:
                    nonlocal n_calls
                    response = case.call(headers=headers)
                    n_calls += 1
                    if response.status_code >= 500:
                        failures.append(f"{case.method} {case.formatted_path} "
                                        f"body={case.body!r:.200} -> {response.status_code}: "
                                        f"{response.text[:300]}")

                try:
                    check()
                except Unsatisfiable:
                    # no way to violate the schema (an operation without inputs)
                    assert mode == GenerationMode.NEGATIVE, op.label
    finally:
        app.state.manager.close()
    print(f"fuzz ({'token' if token else 'open'}): {n_calls} generated calls, "
          f"{len(failures)} 5xx")
    assert n_calls >= 20 * MAX_EXAMPLES, f"only {n_calls} generated calls"
    assert not failures, "\n".join(failures[:10])
