"""``rover sim drive`` and ``rover bench sim`` as subprocesses (they end with os._exit)."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _rover(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "server.cli.main", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=600, check=False)


def test_sim_drive_reports_json() -> None:
    out = _rover("sim", "drive", "--scenario", "flat", "--size", "8", "--seconds", "3",
                 "--mode", "active", "--vx", "0.1", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    for key in ("distance_m", "energy_kj_per_m", "peak_roll_deg", "peak_pitch_deg", "failures", "rtf"):
        assert key in d
    assert 0.2 < d["distance_m"] < 0.35 and d["failures"] == [] and d["energy_kj_per_m"] > 0


def test_sim_drive_rejects_bad_speed() -> None:
    out = _rover("sim", "drive", "--scenario", "flat", "--size", "8", "--seconds", "1", "--vx", "5")
    assert out.returncode == 2 and "exceeds" in out.stderr
