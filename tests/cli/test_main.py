"""The ``rover`` entry point exits with argparse's code, never with a C++ exit-time crash."""

from __future__ import annotations

import subprocess
import sys


def _rover(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "server.cli.main", *argv],
        capture_output=True, text=True, timeout=120, check=False,
    )


def test_building_the_parser_loads_no_ompl() -> None:
    """``rover --help`` builds every subcommand's parser; none of them loads the planner."""
    result = subprocess.run([sys.executable, "-X", "importtime", "-m", "server.cli.main",
                             "--help"], capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    loaded = {line.rsplit("|", 1)[-1].strip() for line in result.stderr.splitlines()
              if line.startswith("import time:")}
    assert "server.cli.serve_cmd" in loaded  # the parsers were built
    assert not {m for m in loaded if m == "ompl" or m.startswith("ompl.")}


def test_help_exits_zero_after_heavy_imports() -> None:
    # a subcommand's --help exits 0 whatever its command loads when it runs.
    result = _rover("mission", "run", "--help")
    assert result.returncode == 0, result.stderr
    assert "--localizer" in result.stdout


def test_usage_error_exits_two_and_names_the_argument() -> None:
    result = _rover("mission", "run", "--site", "9")
    assert result.returncode == 2
    assert "--site" in result.stderr and "invalid choice" in result.stderr
