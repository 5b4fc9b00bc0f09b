"""Figures of the conservatism report (matplotlib Agg): the confusion cells per hazard class
and mode, and example panels of false accepts and false rejects.

An example panel is the true terrain around the motion (heightfield, top view, G), the
rover's footprint at the start and at the planned end, the planned line, the driven path
of R's origin and the positions of R while a fork or hub touched the terrain.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from server.autonomy.rover_spec import RoverSpec  # noqa: E402
from server.campaign.conservatism.hazards import slab_polygons  # noqa: E402
from server.campaign.conservatism.report import CELLS, cell_of  # noqa: E402
from server.campaign.conservatism.verdict import MODES  # noqa: E402
from server.sim.site import Site  # noqa: E402

CELL_COLOURS = {"TA": "#4c9a2a", "FA": "#d62728", "FR": "#ff9f1c", "TR": "#7f7f7f"}
EXAMPLES_PER_FIGURE = 6
VIEW_M = 2.2
"""Half-width of an example panel's view round the motion's middle (m)."""


def confusion_figure(summary: dict[str, Any], out: Path) -> Path:
    """Stacked bars of the four cells per (hazard class, mode)."""
    labels, counts = [], []
    for h, per_mode in summary["by_hazard"].items():
        for m in MODES:
            labels.append(f"{h}\n{m}")
            counts.append([per_mode[m][c] for c in CELLS])
    fig, ax = plt.subplots(figsize=(max(6.0, 0.7 * len(labels) + 2.0), 4.0))
    arr = np.asarray(counts, dtype=float).reshape(-1, len(CELLS))
    bottom = np.zeros(len(labels))
    for k, c in enumerate(CELLS):
        ax.bar(np.arange(len(labels)), arr[:, k], bottom=bottom, color=CELL_COLOURS[c], label=c)
        bottom += arr[:, k]
    ax.set_xticks(np.arange(len(labels)), labels, fontsize=7)
    ax.set_ylabel("motions")
    ax.set_title("planner verdict vs physics outcome (TA/FA accepted, FR/TR rejected)")
    ax.legend(fontsize=8, ncols=4)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _footprint(spec: RoverSpec, x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    fp = spec.footprint_array
    return np.column_stack([x + c * fp[:, 0] - s * fp[:, 1], y + s * fp[:, 0] + c * fp[:, 1]])


def _panel(ax: Any, site: Site, spec: RoverSpec, row: dict[str, Any]) -> None:
    h = np.asarray(site.heightfield_m)
    res = float(site.resolution_m)
    cx, cy = (row["start_x"] + row["end_x"]) / 2, (row["start_y"] + row["end_y"]) / 2
    ia, ja = (max(0, int((c - VIEW_M) / res)) for c in (cx, cy))
    ib, jb = (min(h.shape[k] - 1, int((c + VIEW_M) / res)) for k, c in enumerate((cx, cy)))
    crop = h[ia:ib + 1, ja:jb + 1]
    ax.imshow(crop.T, origin="lower", cmap="terrain",
              extent=(ia * res, ib * res, ja * res, jb * res))
    for fp in site.fragile:  # the hidden hazards the map does not show
        ax.add_patch(plt.Circle((fp.x, fp.y), fp.radius_m, fill=False, color="white", ls=":", lw=1.0))
    for poly in slab_polygons(site):
        ax.plot(*np.vstack([poly, poly[:1]]).T, color="orange", lw=1.0)
    ax.set_xlim(ia * res, ib * res)
    ax.set_ylim(ja * res, jb * res)
    yaw = float(row["heading_rad"])
    for (x, y), style in (((row["start_x"], row["start_y"]), "k-"), ((row["end_x"], row["end_y"]), "k--")):
        box = _footprint(spec, x, y, yaw)
        ax.plot(*np.vstack([box, box[:1]]).T, style, lw=0.8)
        ax.plot(box[:, 0], box[:, 1], "ko", ms=3, mfc="none")
    ax.annotate("", (row["end_x"], row["end_y"]), (row["start_x"], row["start_y"]),
                arrowprops={"arrowstyle": "->", "color": "blue"})
    trace = row.get("trace") or {}
    path = np.asarray(trace.get("path") or [], dtype=float).reshape(-1, 2)
    if len(path):
        ax.plot(path[:, 0], path[:, 1], "m-", lw=1.2)
    hubs = np.asarray(trace.get("hub") or [], dtype=float).reshape(-1, 2)
    if len(hubs):
        ax.plot(hubs[:, 0], hubs[:, 1], "rx", ms=4)
    verdict = "accept" if row["accepted"] else f"reject ({row['reason']})"
    ax.set_title(f"#{row['index']} {row['mode']} {row['hazard']}\n{verdict} / {row['outcome']}", fontsize=7)
    ax.set_xticks([])
    ax.set_yticks([])


def pick_examples(rows: Sequence[dict[str, Any]], count: int) -> list[dict[str, Any]]:
    """Up to ``count`` rows, the first of each (hazard, outcome) first, then in row order."""
    seen: set[tuple[str, str]] = set()
    first: list[dict[str, Any]] = []
    rest: list[dict[str, Any]] = []
    for r in rows:
        key = (str(r["hazard"]), str(r["outcome"]))
        (rest if key in seen else first).append(r)
        seen.add(key)
    return (first + rest)[:count]


def examples_figure(site: Site, spec: RoverSpec, rows: Sequence[dict[str, Any]], cell: str, out: Path) -> Path | None:
    """Up to ``EXAMPLES_PER_FIGURE`` panels of the rows in ``cell`` ("FA"/"FR"), or None."""
    cases = pick_examples([r for r in rows if cell_of(r) == cell], EXAMPLES_PER_FIGURE)
    if not cases or site.heightfield_m is None:
        return None
    cols = min(3, len(cases))
    nrows = math.ceil(len(cases) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.0 * cols, 3.1 * nrows), squeeze=False)
    for ax in axes.ravel()[len(cases):]:
        ax.axis("off")
    for ax, r in zip(axes.ravel(), cases, strict=False):
        _panel(ax, site, spec, r)
    fig.suptitle({"FA": "false accepts", "FR": "false rejects"}.get(cell, cell)
                 + " (black: footprint at start / end, magenta: driven, red x: R while a hub touched, "
                 "white: fragile crust, orange: overhang slab)", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
