"""The mission layer stands apart from the simulator and the web: importing every module of
``server.mission`` loads no simulator, FastAPI or viser package (ARCHITECTURE.md layer 2)."""

import subprocess
import sys

FORBIDDEN = ("server.sim", "pybullet", "fastapi", "viser", "uvicorn", "starlette",
             "server.api", "server.console", "server.campaign")


def test_mission_imports_no_sim_web_or_console_packages() -> None:
    code = (
        "import sys, pkgutil, importlib, server.mission as m\n"
        "for mod in pkgutil.walk_packages(m.__path__, 'server.mission.'):\n"
        "    importlib.import_module(mod.name)\n"
        "getattr(m, 'run_mission'), getattr(m, 'MissionConfig')\n"
        f"bad = [n for n in {FORBIDDEN!r} if any(k == n or k.startswith(n + '.') "
        "for k in sys.modules)]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"server.mission loaded {out.stdout.strip()}"


def test_the_config_loads_without_the_loop() -> None:
    """The API reads the config's defaults at import time: the package loads lazily."""
    code = ("import sys\nfrom server.mission.config import MissionConfig\n"
            "print('server.mission.loop' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.stdout.strip() == "False", out.stderr
