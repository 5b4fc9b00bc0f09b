"""Where a result came from: the code's commit, the date, the machine and its load.

``provenance(command)`` is stamped into stored results (campaign trials, the campaign's
``report.json``, the evaluation benchmarks' JSON) so that ``rover report status`` can say
which numbers were produced at the current commit and which are stale. The commit is the
git HEAD of the checkout this package runs from; ``dirty`` says whether tracked files
differed from it (then the commit does not fully describe the code). Outside a git
checkout the commit is "unknown".
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import subprocess
from functools import lru_cache
from pathlib import Path
from typing import Any

UNKNOWN = "unknown"
REPO_ROOT = Path(__file__).resolve().parents[2]
"""The checkout holding the ``server`` package."""


def _git(*args: str, root: Path = REPO_ROOT) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                             timeout=20.0, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


@lru_cache(maxsize=4)
def code_commit(root: Path = REPO_ROOT) -> tuple[str, bool]:
    """(HEAD commit hash, dirty) of the checkout at ``root``; (UNKNOWN, False) without git.

    Cached per process: a campaign child or a benchmark asks once.
    """
    head = _git("rev-parse", "HEAD", root=root)
    if not head:
        return UNKNOWN, False
    status = _git("status", "--porcelain", "--untracked-files=no", root=root)
    return head, bool(status)


def utc_now() -> str:
    """The current UTC time as ISO 8601 to the second, e.g. '2026-12-16T20:41:25Z'."""
    return dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def provenance(command: str | None = None) -> dict[str, Any]:
    """A JSON-able provenance block: commit, dirty, date_utc, machine, cpus, load, command.

    Args:
        command: The command that produced the result (e.g. "rover bench mission ...").
    """
    commit, dirty = code_commit()
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = []
    return {"commit": commit, "dirty": dirty, "date_utc": utc_now(),
            "machine": platform.node(), "cpus": os.cpu_count(), "load_1_5_15": load,
            "command": command}
