"""The engine stands alone: importing it loads no web, console or simulator package."""

import subprocess
import sys

FORBIDDEN = ("fastapi", "viser", "pybullet", "uvicorn", "starlette")


def test_engine_imports_no_web_or_sim_packages() -> None:
    code = (
        "import sys, pkgutil, importlib, server.autonomy as a\n"
        "for m in pkgutil.walk_packages(a.__path__, 'server.autonomy.'):\n"
        "    importlib.import_module(m.name)\n"
        f"bad = [n for n in {FORBIDDEN!r} if n in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.stdout.strip() == "", f"server.autonomy loaded {out.stdout.strip()}: {out.stderr}"
