"""The console in real headless Chromium: a viewer without the token sees but cannot
command; the operator (login URL) clicks the terrain, sees the goal, presses Plan.

Runs the real server (``rover serve``: API + console) on loopback ports, and drives Debian's
Chromium through Playwright (no browser download). The screenshot is kept as an artifact in
``test-artifacts/console.png``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from tests.console.conftest import free_port

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
TOKEN = "browser-token-5d1"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
ARGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
]


def _wait(pred, timeout_s: float, what: str):  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            value = pred()
            if value:
                return value
        except (httpx.HTTPError, KeyError):
            pass
        time.sleep(0.3)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def _canvas_box(page):  # type: ignore[no-untyped-def]
    boxes = [b for c in page.locator("canvas").all() if (b := c.bounding_box())]
    assert boxes, "the console shows no canvas"
    return max(boxes, key=lambda b: b["width"] * b["height"])  # the 3-D view


@pytest.fixture
def served(tmp_path: Path):  # type: ignore[no-untyped-def]
    api_port, console_port = free_port(), free_port()
    env = {**os.environ, "ROVER_SITE_SIZE_M": "16", "ROVER_DB_PATH": str(tmp_path / "db.sqlite3"),
           "ROVER_API_TOKEN": TOKEN, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli.main", "serve", "--port", str(api_port),
         "--console-port", str(console_port), "--site", "1"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    api = f"http://127.0.0.1:{api_port}/api/v1"
    try:
        _wait(lambda: httpx.get(f"{api}/health", timeout=2).status_code == 200, 120, "the API")
        yield api, f"http://127.0.0.1:{console_port}/"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_click_terrain_then_plan_in_chromium(served, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from playwright.sync_api import sync_playwright

    api, console_url = served
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            # A viewer (no token): sees the scene and a read-only note, its clicks add nothing.
            viewer = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
            viewer.set_default_timeout(120_000)
            viewer.goto(console_url)
            viewer.get_by_text("read-only view", exact=False).first.wait_for()
            time.sleep(4.0)
            vbox = _canvas_box(viewer)
            viewer.mouse.click(vbox["x"] + 0.5 * vbox["width"], vbox["y"] + 0.5 * vbox["height"])
            viewer.get_by_text("Plan", exact=True).first.click()
            time.sleep(2.0)
            viewer.screenshot(path=str(ARTIFACTS / "console-viewer.png"))
            state = httpx.get(f"{api}/goals/state", timeout=2).json()
            assert state["goals"] == [] and state["plan_version"] == 0
            # The operator logs in with the printed login URL.
            page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
            page.set_default_timeout(120_000)  # a loaded 2-core machine renders slowly
            page.goto(f"{console_url}?token={TOKEN}")
            page.get_by_text("Plan", exact=True).first.wait_for()
            time.sleep(4.0)  # let the terrain mesh arrive and render
            assert page.get_by_text("read-only view", exact=False).count() == 0
            page.get_by_text("follow rover").first.wait_for()  # its own camera toggle
            page.get_by_text("best cost while planning").first.wait_for()
            box = _canvas_box(page)
            page.screenshot(path=str(ARTIFACTS / "console-start.png"))
            # The camera looks at the site centre: click around the centre of the canvas
            # until one click lands a goal the planner accepts.
            goals = 0
            for fx, fy in ((0.5, 0.5), (0.55, 0.5), (0.45, 0.55), (0.5, 0.45), (0.6, 0.55)):
                page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
                goals = _wait(lambda: len(httpx.get(f"{api}/goals", timeout=2).json()["goals"]),
                              10, "the clicked goal")
                if goals:
                    break
            assert goals >= 1, "clicking the terrain added no goal"
            page.get_by_text("Plan", exact=True).first.click()
            state = _wait(lambda: (s := httpx.get(f"{api}/goals/state", timeout=2).json())
                          ["plan_version"] > 0 and s, 90, "a plan")
            assert len(state["plan"]["poses"]) >= 2
            time.sleep(2.0)
            page.screenshot(path=str(ARTIFACTS / "console.png"))
            plot = page.get_by_text("best cost while planning").first
            plot.scroll_into_view_if_needed()
            time.sleep(1.0)
            page.screenshot(path=str(ARTIFACTS / "console-planner.png"))
        finally:
            browser.close()
