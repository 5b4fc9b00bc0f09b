"""The ``rover`` entry point exits with argparse's code, never with a C++ exit-time crash."""

from __future__ import annotations

import subprocess
import sys


def _rover(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "server.cli.main", *argv],
        capture_output=True, text=True, timeout=120, check=False,
    )


def test_help_exits_zero_after_heavy_imports() -> None:
    # ``mission run`` imports the planner (ompl) at registration; --help must still exit 0.
    result = _rover("mission", "run", "--help")
    assert result.returncode == 0, result.stderr
    assert "--localizer" in result.stdout


def test_usage_error_exits_two_and_names_the_argument() -> None:
    result = _rover("mission", "run", "--site", "9")
    assert result.returncode == 2
    assert "--site" in result.stderr and "invalid choice" in result.stderr
