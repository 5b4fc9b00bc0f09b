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


def _stages() -> list[list[tuple[str, str]]]:
    """The Dockerfile's instructions, one list per stage (split at FROM)."""
    stages: list[list[tuple[str, str]]] = []
    for op, arg in _dockerfile():
        if op == "FROM":
            stages.append([])
        stages[-1].append((op, arg))
    return stages


def test_every_copied_file_exists() -> None:
    for op, arg in _dockerfile():
        if op != "COPY" or arg.startswith("--from"):
            continue
        *sources, _dest = shlex.split(arg)
        for src in sources:
            assert (ROOT / src).exists(), f"the Dockerfile copies {src}, which is missing"


def test_image_runs_the_same_steps_as_make_demo() -> None:
    build, runtime = _stages()
    env = " ".join(arg for op, arg in build + runtime if op == "ENV")
    venv = re.search(r"VENV=(\S+)", env)
    assert venv is not None, "the image must set VENV like the Makefile does"
    # make demo = bootstrap (VENV=$(VENV) bash scripts/bootstrap.sh) + $(PY) -m ... demo
    assert "demo: bootstrap" in (ROOT / "Makefile").read_text()
    boot = _make_recipe("$(STAMP)")[0]
    assert boot == "VENV=$(VENV) bash scripts/bootstrap.sh"
    assert [arg for op, arg in build if op == "RUN"] == ["bash scripts/bootstrap.sh"]
    demo = _make_recipe("demo")
    assert demo == ["$(PY) -m server.cli.main demo"]
    cmd = json.loads(next(arg for op, arg in runtime if op == "CMD"))
    expected = shlex.split(demo[0].replace("$(PY)", f"{venv.group(1)}/bin/python"))
    assert cmd == expected
    # the runtime stage gets the venv and the sources the server reads
    copied = " ".join(arg for op, arg in runtime if op == "COPY")
    assert f"--from=build {venv.group(1)} {venv.group(1)}" in copied
    for needed in ("server/", "web/"):
        assert needed in copied


def test_runtime_stage_is_unprivileged_and_lean() -> None:
    build, runtime = _stages()
    users = [arg for op, arg in runtime if op == "USER"]
    assert users and users[-1] not in ("root", "0"), "the image must not run as root"
    assert "ROVER_RUNTIME=1" in " ".join(arg for op, arg in build if op == "ENV")
    text = " ".join(arg for _, arg in runtime)
    assert "chromium" not in text and "[dev]" not in text and "playwright" not in text
    # bootstrap in runtime mode installs neither the browser nor the dev extras
    boot_sh = (ROOT / "scripts" / "bootstrap.sh").read_text()
    assert "libusb-1.0-0" in boot_sh and 'pip install -q -e ".[dev]"' in boot_sh
    runtime_branch = boot_sh.split('if [ "$RUNTIME" = 1 ]; then', 1)[1].split("else", 1)[0]
    assert "pip install -q --no-cache-dir ." in runtime_branch
    assert 'if [ "$RUNTIME" != 1 ]; then\n    dpkg -s chromium' in boot_sh


def test_healthcheck_covers_api_and_console() -> None:
    health = next(arg for op, arg in _stages()[-1] if op == "HEALTHCHECK")
    cmd = json.loads(health.split("CMD", 1)[1])
    assert cmd[-2:] == ["server.cli.main", "health"]
    from server.cli.main import build_parser

    args = build_parser().parse_args(["health"])
    assert args.no_console is False  # by default both ports are asked


def test_compose_serves_on_the_network_only_with_a_token() -> None:
    df = _dockerfile()
    env = " ".join(arg for op, arg in df if op == "ENV")
    assert "ROVER_HOST=0.0.0.0" in env
    assert {"EXPOSE"} <= {op for op, _ in df}
    compose = yaml.safe_load((ROOT / "docker" / "compose.yml").read_text())
    svc = compose["services"]["rover"]
    assert svc["build"]["dockerfile"] == "docker/Dockerfile" and svc["build"]["context"] == ".."
    assert svc["environment"]["ROVER_API_TOKEN"].startswith("${ROVER_API_TOKEN:?")
    assert svc["environment"]["ROVER_SITE"].startswith("${ROVER_SITE")
    ports = {p.split(":")[-1] for p in svc["ports"]}
    assert ports == {"8000", "8080"}


def test_stop_grace_covers_the_mission_stop_timeout() -> None:
    from server.api.settings import Settings

    svc = yaml.safe_load((ROOT / "docker" / "compose.yml").read_text())["services"]["rover"]
    grace = svc["stop_grace_period"]
    assert grace.endswith("s")
    s = Settings(_env_file=None)  # type: ignore[call-arg]
    assert float(grace[:-1]) >= s.mission_stop_timeout_s + s.shutdown_grace_s
