"""Shared test set-up.

ompl 1.7.0, open3d and pybullet in one process can crash in C++ destructors at interpreter
exit. The session's result is final once pytest has reported it, so the process leaves
with that status through ``os._exit`` and a finished, green run always exits 0.
"""

from __future__ import annotations

import os
import sys

import pytest


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    status = getattr(config, "_europa_exitstatus", None)
    if status is not None:
        reporter = config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter._tw.flush()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(status))


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    session.config._europa_exitstatus = exitstatus  # type: ignore[attr-defined]
