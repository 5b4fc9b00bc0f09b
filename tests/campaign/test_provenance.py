"""Provenance: the commit, date, machine and load stamped into stored results."""

from __future__ import annotations

import subprocess

from server.campaign.provenance import REPO_ROOT, code_commit, provenance


def test_provenance_names_this_checkouts_commit() -> None:
    head = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()
    assert code_commit()[0] == head
    p = provenance("rover x")
    assert p["commit"] == head and p["command"] == "rover x" and p["date_utc"].endswith("Z")
    assert len(p["load_1_5_15"]) == 3


def test_code_commit_outside_git_is_unknown(tmp_path) -> None:
    assert code_commit(tmp_path) == ("unknown", False)
