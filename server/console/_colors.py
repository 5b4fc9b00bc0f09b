"""Console colours: elevation ramp and mobility-mode colours (one source for the legend too)."""

from __future__ import annotations

import numpy as np

MODE_COLORS: dict[str, tuple[int, int, int]] = {
    "passive": (40, 170, 255),  # locked limbs: blue
    "active": (255, 120, 20),  # active suspension: orange
}
"""RGB per mobility mode (PathPose.mode values)."""

TRACK_COLOR = (30, 220, 90)
GOAL_COLOR = (230, 30, 60)
WINDOW_COLOR = (200, 200, 255)

# Elevation palette: deep blue-grey hollows, teal, sand, to bright salt crests.
_RAMP = np.array(
    [[35, 45, 90], [60, 120, 150], [175, 165, 120], [225, 205, 160], [255, 250, 240]],
    dtype=float,
)


def elevation_colors(z: np.ndarray) -> np.ndarray:
    """Map heights (m) to uint8 RGB along the ramp, scaled to the 1st-99th percentile."""
    z = np.asarray(z, dtype=float)
    if z.size == 0:
        return np.zeros((0, 3), dtype=np.uint8)
    lo, hi = np.percentile(z, [1.0, 99.0])
    s = np.clip((z - lo) / max(hi - lo, 1e-6), 0.0, 1.0) * (len(_RAMP) - 1)
    i = np.minimum(s.astype(int), len(_RAMP) - 2)
    f = (s - i)[:, None]
    rgb = _RAMP[i] * (1 - f) + _RAMP[i + 1] * f
    return np.round(rgb).astype(np.uint8)


def mode_segment_colors(modes: list[str]) -> np.ndarray:
    """(N, 2, 3) uint8 colours for N path segments given each segment's start-pose mode."""
    out = np.zeros((len(modes), 2, 3), dtype=np.uint8)
    for k, m in enumerate(modes):
        if m not in MODE_COLORS:
            raise ValueError(f"unknown mobility mode {m!r}; expected one of {sorted(MODE_COLORS)}")
        out[k, :] = MODE_COLORS[m]
    return out


def legend_markdown() -> str:
    """A small legend for the GUI panel."""
    def swatch(rgb: tuple[int, int, int]) -> str:
        return f"<span style='color:rgb{rgb}'>&#9632;</span>"

    return (
        f"{swatch(MODE_COLORS['passive'])} passive (locked limbs) &nbsp; "
        f"{swatch(MODE_COLORS['active'])} active suspension &nbsp; "
        f"{swatch(TRACK_COLOR)} executed"
    )
