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


def test_demo_honours_rover_site(monkeypatch: pytest.MonkeyPatch) -> None:
    """``rover demo`` leaves the site to ROVER_SITE (it used to force site 1)."""
    from server.cli import demo_cmd
    from server.cli.serve_cmd import settings_from_args

    seen = []
    monkeypatch.setattr(demo_cmd, "serve", lambda args, banner: seen.append(args) or 0)
    assert run(["demo"]) == 0
    monkeypatch.setenv("ROVER_SITE", "3")
    monkeypatch.chdir(ROOT / "tests")
    assert settings_from_args(seen[0]).site == 3


def test_generated_token_login_urls_and_quick_shutdown(tmp_path: Path) -> None:
    """No token configured: one is generated and printed in the login URLs (as Jupyter);
    with a telemetry websocket open, SIGTERM stops the server within the 5 s grace."""
    from websockets.sync.client import connect

    port = _free_port()
    env = {k: v for k, v in os.environ.items() if k != "ROVER_API_TOKEN"}
    env.update(PYTHONPATH=str(ROOT), ROVER_DB_PATH=str(tmp_path / "db.sqlite3"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli.main", "serve", "--port", str(port), "--no-prebuild",
         "--no-console"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    lines: list[str] = []
    try:
        while not any("/docs?token=" in ln for ln in lines):
            line = proc.stdout.readline()
            assert line, "rover serve ended early:\n" + "".join(lines)
            lines.append(line)
        docs = next(ln for ln in lines if "/docs?token=" in ln).split()[-1]
        token = docs.split("?token=")[1]
        assert len(token) >= 24 and any("generated" in ln for ln in lines)
        base = f"http://127.0.0.1:{port}/api/v1"
        deadline = time.monotonic() + 60
        while True:
            try:
                assert httpx.get(f"{base}/health", timeout=1).json()["auth_required"] is True
                break
            except httpx.HTTPError:
                assert time.monotonic() < deadline, "no answer within 60 s"
                time.sleep(0.3)
        assert httpx.delete(f"{base}/goals", timeout=5).status_code == 401
        auth = {"Authorization": f"Bearer {token}"}
        assert httpx.delete(f"{base}/goals", headers=auth, timeout=5).status_code == 200
        with httpx.Client(follow_redirects=True) as c:  # the login URL sets a cookie
            assert c.get(docs, timeout=5).status_code == 200
            assert c.delete(f"{base}/goals", timeout=5).status_code == 200
        ws = connect(f"ws://127.0.0.1:{port}/api/v1/telemetry?token={token}", open_timeout=10)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        stopped_s = time.monotonic() - t0
        ws.close()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert stopped_s < 6.0, f"shutdown took {stopped_s:.1f} s"
