"""``rover serve``: refuses a public bind without a token; serves the API as a real process."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from server.cli.main import build_parser, run

ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_parser_defaults() -> None:
    args = build_parser().parse_args(["serve"])
    assert (args.host, args.port, args.console_port, args.site) == (None, None, None, None)
    args = build_parser().parse_args(["demo", "--port", "9001"])
    assert args.port == 9001


def test_public_bind_without_token_is_refused(monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv("ROVER_API_TOKEN", raising=False)
    monkeypatch.chdir(ROOT / "tests")  # no .env here
    assert run(["serve", "--host", "0.0.0.0", "--no-console", "--no-prebuild"]) == 2
    assert "ROVER_API_TOKEN" in capsys.readouterr().err


def test_serve_process_answers_and_exits_cleanly(tmp_path: Path) -> None:
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROVER_DB_PATH": str(tmp_path / "db.sqlite3"), "ROVER_API_TOKEN": "tok"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli.main", "serve", "--port", str(port), "--no-prebuild",
         "--site", "2"], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    try:
        deadline = time.monotonic() + 60
        health = None
        while time.monotonic() < deadline and health is None:
            try:
                health = httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=1).json()
            except httpx.HTTPError:
                time.sleep(0.3)
        assert health is not None, "rover serve did not answer within 60 s"
        assert health["site"] == 2 and health["auth_required"] is True
        r = httpx.delete(f"http://127.0.0.1:{port}/api/v1/goals", timeout=5)
        assert r.status_code == 401
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out
    assert f"http://127.0.0.1:{port}/docs" in out
