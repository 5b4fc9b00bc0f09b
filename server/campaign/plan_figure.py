"""Figure of a planned path over the map's elevation, coloured by mobility mode."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from server.autonomy.path import Mode, PlannedPath

MODE_COLOURS = {Mode.PASSIVE: "#1f77b4", Mode.ACTIVE: "#d62728"}


def save_plan_figure(
    terrain_map: Any,
    path: PlannedPath,
    out_png: str | Path,
    start: Sequence[float] | None = None,
    goals: Sequence[Sequence[float]] = (),
) -> Path:
    """Write a PNG: elevation (m) as an image, the path's segments coloured by mode."""
    import matplotlib  # heavy: loaded only when a plan figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # after use("Agg"): no display needed

    elev = terrain_map.elevation(resolution_m=max(terrain_map.resolution_m, 0.1))
    h = elev.heights
    nx, ny = h.shape
    r = elev.resolution_m
    extent = (elev.x0 - r / 2, elev.x0 + (nx - 0.5) * r, elev.y0 - r / 2, elev.y0 + (ny - 0.5) * r)
    fig, ax = plt.subplots(figsize=(7.5, 6.5), dpi=120)
    im = ax.imshow(h.T, origin="lower", extent=extent, cmap="gist_earth", interpolation="nearest")
    fig.colorbar(im, ax=ax, label="elevation (m)")
    xy = path.positions()[:, :2]
    for i in range(len(path.poses) - 1):
        m = path.poses[i + 1].mode if path.poses[i + 1].mode == Mode.ACTIVE else path.poses[i].mode
        ax.plot(xy[i:i + 2, 0], xy[i:i + 2, 1], color=MODE_COLOURS[m], lw=2.2)
    for mode, colour in MODE_COLOURS.items():
        ax.plot([], [], color=colour, lw=2.2, label=f"{mode.value}")
    if start is not None:
        ax.plot(start[0], start[1], "o", color="white", mec="black", ms=8, label="start")
    if goals:
        g = np.asarray([tuple(v[:2]) for v in goals])
        ax.plot(g[:, 0], g[:, 1], "*", color="yellow", mec="black", ms=13, label="goal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{path.planner}: {path.status}, cost {path.cost:.1f}, length {path.length_m:.1f} m")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_aspect("equal")
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
