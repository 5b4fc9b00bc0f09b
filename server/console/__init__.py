"""The viser operator console: click goals, see mode-coloured plans, watch the rover drive.

It reads MissionManager snapshots and sends commands through the manager, like any API
client; it owns no mission state of its own.
"""

from server.console._colors import MODE_COLORS, elevation_colors, mode_segment_colors
from server.console._console import Console, start_console
from server.console._display_mesh import decimate_mesh, display_mesh
from server.console._geometry import height_window_segments, plan_segments, rover_limbs
from server.console._picking import GoalPicker

__all__ = [
    "MODE_COLORS",
    "Console",
    "GoalPicker",
    "decimate_mesh",
    "display_mesh",
    "elevation_colors",
    "height_window_segments",
    "mode_segment_colors",
    "plan_segments",
    "rover_limbs",
    "start_console",
]
