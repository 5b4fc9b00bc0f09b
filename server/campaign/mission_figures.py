"""Figures of one mission like the paper's Fig. 5 (matplotlib, headless Agg backend).

Top: planned vs executed ground track of R in G. Bottom: planned vs executed wheel-4
contact height against distance driven. Inputs are the arrays a MissionResult carries in
``trace`` (see server/mission/loop.py) and its plans.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from server.autonomy.path import Mode, PlannedPath  # noqa: E402


def _distance_along(xy: np.ndarray) -> np.ndarray:
    if len(xy) == 0:
        return np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])


def plot_mission(trace: dict[str, Any], plans: Sequence[PlannedPath],
                 goals: Sequence[tuple[float, float]], out_dir: Path,
                 title: str = "") -> list[Path]:
    """Write path.png (ground tracks) and wheel4_height.png; returns the paths.

    Args:
        trace: Arrays "truth_xyz" (M, 3), "estimate_xyz" (M, 3), "contacts" (M, 4, 3),
            "planned_wheel4_z" (M,) NaN where no plan was active.
        plans: Every plan of the mission in order (the last one drawn boldest).
        goals: Goals (x, y) in G.
        out_dir: Folder to write into (created).
        title: Figure title prefix.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    truth = np.asarray(trace["truth_xyz"], dtype=float).reshape(-1, 3)
    est = np.asarray(trace["estimate_xyz"], dtype=float).reshape(-1, 3)
    written = []

    fig, ax = plt.subplots(figsize=(6.5, 6.0))
    for i, plan in enumerate(plans):
        if not plan.poses:
            continue
        p = plan.positions()
        last = i == len(plans) - 1
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=2.0 if last else 0.8,
                alpha=1.0 if last else 0.4, label="planned" if last else None)
        act = np.array([pp.mode is Mode.ACTIVE for pp in plan.poses])
        if last and act.any():
            ax.plot(p[act, 0], p[act, 1], ".", color="tab:orange", ms=4,
                    label="planned (active suspension)")
    ax.plot(truth[:, 0], truth[:, 1], "-", color="k", lw=1.5, label="executed (truth)")
    if len(est):
        ax.plot(est[:, 0], est[:, 1], ":", color="tab:green", lw=1.0, label="estimate")
    if len(goals):
        g = np.asarray(goals, dtype=float)
        ax.plot(g[:, 0], g[:, 1], "r*", ms=12, label="goals")
    if len(truth):
        ax.plot(truth[0, 0], truth[0, 1], "ko", ms=6, label="start")
    ax.set_xlabel("x_G [m]")
    ax.set_ylabel("y_G [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{title} planned vs executed path of R".strip())
    fig.tight_layout()
    path_png = out_dir / "path.png"
    fig.savefig(path_png, dpi=110)
    plt.close(fig)
    written.append(path_png)

    contacts = np.asarray(trace["contacts"], dtype=float).reshape(-1, 4, 3)
    planned_z = np.asarray(trace["planned_wheel4_z"], dtype=float).reshape(-1)
    s = _distance_along(truth[:, :2])
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    if len(contacts):
        ax.plot(s, planned_z, "-", color="tab:blue", label="planned wheel 4")
        ax.plot(s, contacts[:, 3, 2], "-", color="k", lw=1.0, label="executed wheel 4")
    ax.set_xlabel("distance driven [m]")
    ax.set_ylabel("contact height z_G [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{title} wheel-4 contact height".strip())
    fig.tight_layout()
    w4_png = out_dir / "wheel4_height.png"
    fig.savefig(w4_png, dpi=110)
    plt.close(fig)
    written.append(w4_png)
    return written
