"""Scene drawing for the console: terrain, goals, planned path, executed track, rover.

Each method redraws one layer under a fixed scene name, so a redraw replaces the old one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from server.autonomy.path import PlannedPath
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose
from server.console._colors import (
    GOAL_COLOR,
    TRACK_COLOR,
    WINDOW_COLOR,
    mode_segment_colors,
)
from server.console._geometry import (
    height_window_segments,
    plan_segments,
    rover_limbs,
    track_segments,
)

_WHEEL_AXIS_WXYZ = (np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)  # cylinder axis z -> R's y


class SceneLayers:
    """Owns the viser scene nodes of the console.

    Args:
        server: The viser server (its scene is shared by every browser).
        spec: The rover, for drawing it.
    """

    def __init__(self, server: viser.ViserServer, spec: RoverSpec) -> None:
        self._server = server
        self._spec = spec
        self._rover_nodes: dict[str, Any] = {}
        self._goal_nodes: list[Any] = []
        self._layer_nodes: dict[str, Any] = {}
        self.plans_drawn = 0

    def terrain(self, mesh: Any) -> None:
        """Show the (decimated, vertex-coloured) terrain ``trimesh.Trimesh``."""
        self._server.scene.add_mesh_trimesh("/terrain", mesh, cast_shadow=False)

    def goals(self, goals: list[tuple[float, float, float]]) -> None:
        """Goal markers (numbered) at (x, y, z) in G; replaces the previous markers."""
        for node in self._goal_nodes:
            node.remove()
        self._goal_nodes = []
        for k, (x, y, z) in enumerate(goals):
            self._goal_nodes.append(self._server.scene.add_icosphere(
                f"/goals/g{k}", radius=0.25, color=GOAL_COLOR, position=(x, y, z + 0.25)))
            self._goal_nodes.append(self._server.scene.add_label(
                f"/goals/g{k}_label", f"goal {k + 1}", position=(x, y, z + 0.7)))

    def plan(self, plan: PlannedPath | None) -> None:
        """The planned path coloured by mode, and its body-height window bars."""
        if plan is None or len(plan.poses) < 2:
            self._remove("/plan/path")
            self._remove("/plan/window")
            return
        segs, modes = plan_segments(plan)
        lifted = segs + np.array([0.0, 0.0, 0.08])
        self._layer_nodes["/plan/path"] = self._server.scene.add_line_segments(
            "/plan/path", lifted, mode_segment_colors(modes), thickness=0.08)
        bars = height_window_segments(plan)
        if len(bars):
            self._layer_nodes["/plan/window"] = self._server.scene.add_line_segments(
                "/plan/window", bars, WINDOW_COLOR, thickness=0.02)
        self.plans_drawn += 1

    def track(self, track: list[tuple[float, float, float]]) -> None:
        segs = track_segments(track)
        if len(segs):
            self._layer_nodes["/track"] = self._server.scene.add_line_segments(
                "/track", segs, TRACK_COLOR, thickness=0.06)
        else:
            self._remove("/track")

    def rover(self, world_from_rover: Pose, contacts_world: np.ndarray | None = None) -> None:
        """Draw (first call) or move the rover: chassis, limbs and wheels from RoverSpec."""
        s = self._spec
        scene = self._server.scene
        limbs, wheels = rover_limbs(s, world_from_rover, contacts_world)
        if "chassis" not in self._rover_nodes:
            self._rover_nodes["chassis"] = scene.add_box(
                "/rover/chassis", color=(200, 200, 210), dimensions=s.chassis_size_m)
            for i in range(4):
                self._rover_nodes[f"w{i}"] = scene.add_cylinder(
                    f"/rover/wheel{i + 1}", radius=s.wheel_radius_m, height=s.wheel_width_m,
                    color=(40, 40, 40))
        chassis = self._rover_nodes["chassis"]
        chassis.position = world_from_rover.position
        chassis.wxyz = world_from_rover.quat_wxyz
        yaw_q = Pose.from_xyz_rpy(0, 0, 0, *world_from_rover.rpy()).quat_wxyz
        wheel_q = _quat_mul(yaw_q, np.array(_WHEEL_AXIS_WXYZ))
        for i in range(4):
            node = self._rover_nodes[f"w{i}"]
            node.position = wheels[i]
            node.wxyz = wheel_q
        pts = np.concatenate([limbs[:, 0:2], limbs[:, 1:3]], axis=0)
        scene.add_line_segments("/rover/limbs", pts, (120, 120, 130), thickness=0.05)

    def _remove(self, name: str) -> None:
        node = self._layer_nodes.pop(name, None)
        if node is not None:
            node.remove()


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])
