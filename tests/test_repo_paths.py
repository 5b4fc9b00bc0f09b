"""The repository holds no absolute machine paths (issue 19: a clean record).

Docs, code and configs name repository paths or commands, never a folder of one machine
(``/work/...``, ``/home/<user>``, ``/root/...`` or a scratch folder under ``/tmp``).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MACHINE_PATH = re.compile(r"(?<![\w.])(/work/|/home/[a-z]|/root/|/tmp/[A-Za-z0-9_]+/)")
TEXT_SUFFIXES = {".md", ".py", ".toml", ".yml", ".yaml", ".json", ".sh", ".html", ".js", ".cfg", ".txt"}


def _tracked_text_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True)
    files = [ROOT / line for line in out.stdout.splitlines()]
    return [f for f in files if f.suffix in TEXT_SUFFIXES or f.name in {"Makefile", "Dockerfile"}]


def test_pattern_catches_machine_paths() -> None:
    assert MACHINE_PATH.search("see /tmp/lead/hubdiag.py")
    assert MACHINE_PATH.search("--out /work/runs/table1")
    assert not MACHINE_PATH.search("--out runs/table1 under docs/runs/x.md")
    assert not MACHINE_PATH.search("written to tmp_path / 'x'")


def test_no_absolute_machine_paths_in_tracked_files() -> None:
    hits = []
    for f in _tracked_text_files():
        if f == Path(__file__).resolve() or not f.is_file():
            continue
        for n, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            if MACHINE_PATH.search(line):
                hits.append(f"{f.relative_to(ROOT)}:{n}: {line.strip()[:120]}")
    assert not hits, "absolute machine paths (use a repo path or a command):\n" + "\n".join(hits)
