"""The container does what ``make demo`` does: same bootstrap script, same demo command."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def _dockerfile() -> list[tuple[str, str]]:
    """(INSTRUCTION, argument) pairs, continuation lines joined, comments dropped."""
    text = (ROOT / "docker" / "Dockerfile").read_text()
    text = re.sub(r"\\\n", " ", text)
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def _make_recipe(target: str) -> list[str]:
    lines = (ROOT / "Makefile").read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(f"{target}:"))
    recipe = []
    for ln in lines[start + 1:]:
        if not ln.startswith("\t"):
            break
        recipe.append(ln.strip())
    return recipe


def test_image_runs_the_same_steps_as_make_demo() -> None:
    df = _dockerfile()
    env = " ".join(arg for op, arg in df if op == "ENV")
    venv = re.search(r"VENV=(\S+)", env)
    assert venv is not None, "the image must set VENV like the Makefile does"
    # make demo = bootstrap (VENV=$(VENV) bash scripts/bootstrap.sh) + $(PY) -m ... demo
    assert "demo: bootstrap" in (ROOT / "Makefile").read_text()
    boot = _make_recipe("$(STAMP)")[0]
    assert boot == "VENV=$(VENV) bash scripts/bootstrap.sh"
    runs = [arg for op, arg in df if op == "RUN"]
    assert runs == ["bash scripts/bootstrap.sh"], runs  # VENV comes from ENV
    demo = _make_recipe("demo")
    assert demo == ["$(PY) -m server.cli.main demo"]
    cmd = json.loads(next(arg for op, arg in df if op == "CMD"))
    expected = shlex.split(demo[0].replace("$(PY)", f"{venv.group(1)}/bin/python"))
    assert cmd == expected
    # bootstrap.sh installs libusb (open3d) and the pinned deps from pyproject
    boot_sh = (ROOT / "scripts" / "bootstrap.sh").read_text()
    assert "libusb-1.0-0" in boot_sh and 'pip install -q -e ".[dev]"' in boot_sh
    copied = " ".join(arg for op, arg in df if op == "COPY")
    for needed in ("pyproject.toml", "scripts/", "server/", "web/"):
        assert needed in copied


def test_image_serves_on_the_network_only_with_a_token() -> None:
    df = _dockerfile()
    env = " ".join(arg for op, arg in df if op == "ENV")
    assert "ROVER_HOST=0.0.0.0" in env
    health = next(arg for op, arg in df if op == "HEALTHCHECK")
    assert "/api/v1/health" in health
    assert {"EXPOSE"} <= {op for op, _ in df}
    compose = yaml.safe_load((ROOT / "docker" / "compose.yml").read_text())
    svc = compose["services"]["rover"]
    assert svc["build"]["dockerfile"] == "docker/Dockerfile" and svc["build"]["context"] == ".."
    assert svc["environment"]["ROVER_API_TOKEN"].startswith("${ROVER_API_TOKEN:?")
    ports = {p.split(":")[-1] for p in svc["ports"]}
    assert ports == {"8000", "8080"}
