"""Pure geometry for the console's scene: path segments, height windows, rover limbs.

Everything is in the world frame G (m); plans are the engine's ``PlannedPath``.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.path import PlannedPath
from server.autonomy.rover_spec import RoverSpec
from server.autonomy.transforms import Pose


def plan_segments(plan: PlannedPath) -> tuple[np.ndarray, list[str]]:
    """Line segments between consecutive path poses and the mode of each segment.

    Returns:
        ((N-1, 2, 3) segment end points of R in G, the mode of each segment's start pose).
    """
    if len(plan.poses) < 2:
        return np.zeros((0, 2, 3)), []
    p = plan.positions()
    segs = np.stack([p[:-1], p[1:]], axis=1)
    return segs, [q.mode.value for q in plan.poses[:-1]]


def height_window_segments(plan: PlannedPath, every: int = 4) -> np.ndarray:
    """Vertical bars from the minimum to the maximum safe body height at every k-th pose.

    Returns:
        (M, 2, 3) segments at each pose's (x, y), from ``body_z_min_m`` to ``body_z_max_m``.
    """
    bars = [
        [[q.pose.x, q.pose.y, q.body_z_min_m], [q.pose.x, q.pose.y, q.body_z_max_m]]
        for q in plan.poses[:: max(1, every)]
        if np.isfinite(q.body_z_min_m) and np.isfinite(q.body_z_max_m)
    ]
    return np.array(bars, float).reshape(-1, 2, 3)


def track_segments(track: list[tuple[float, float, float]], lift_m: float = 0.05) -> np.ndarray:
    """Segments of the executed track, lifted slightly so it is not hidden in the terrain."""
    if len(track) < 2:
        return np.zeros((0, 2, 3))
    p = np.asarray(track, float) + np.array([0.0, 0.0, lift_m])
    return np.stack([p[:-1], p[1:]], axis=1)


def rover_limbs(
    spec: RoverSpec, world_from_rover: Pose, contacts_world: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Hip, knee and wheel-centre points of the four limbs, for drawing.

    Args:
        spec: The rover.
        world_from_rover: Pose of R in G.
        contacts_world: (4, 3) wheel contacts in G, or None for the nominal stance.

    Returns:
        ((4, 3, 3) hip, knee and steering-top points per limb, (4, 3) wheel centres) in G.
    """
    t = world_from_rover.matrix()
    rot, pos = t[:3, :3], t[:3, 3]
    hips = spec.hip_array @ rot.T + pos
    if contacts_world is None:
        c_r = np.column_stack([spec.footprint_array, np.full(4, spec.contact_z_nominal_m)])
        contacts_world = c_r @ rot.T + pos
    contacts_world = np.asarray(contacts_world, float).reshape(4, 3)
    up = rot[:, 2]
    wheels = contacts_world + spec.wheel_radius_m * up
    ankles = wheels + spec.steering_link_m * up
    limbs = np.zeros((4, 3, 3))
    a, b = spec.upper_link_m, spec.lower_link_m
    for i in range(4):
        d = ankles[i] - hips[i]
        dist = float(np.clip(np.linalg.norm(d), 1e-6, a + b - 1e-6))
        u = d / max(np.linalg.norm(d), 1e-9)
        # Knee in the plane of the hip-ankle line and the body's up axis, bent upward.
        n = up - np.dot(up, u) * u
        n = n / max(np.linalg.norm(n), 1e-9)
        along = (a * a - b * b + dist * dist) / (2 * dist)
        h = np.sqrt(max(a * a - along * along, 0.0))
        limbs[i] = [hips[i], hips[i] + along * u + h * n, ankles[i]]
    return limbs, wheels
