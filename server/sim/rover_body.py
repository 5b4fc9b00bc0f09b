"""The rover's body as a triangle mesh in its nominal pose, in the rover frame R.

Used to compute the LiDAR self-mask: the rays that would hit the rover's own chassis,
limbs, hubs or wheels. Shapes come from RoverSpec: the chassis box, per limb an upper and a
lower link (cylinders of ``limb_link_radius_m``) from the hip through a knee solved by
two-link inverse kinematics, a vertical steering link down to the wheel centre, the wheel
(a cylinder along R's y axis) and its hub on the inner side.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from server.autonomy.rover_spec import RoverSpec


def _cylinder(a: np.ndarray, b: np.ndarray, radius_m: float) -> o3d.geometry.TriangleMesh:
    """A closed cylinder from point a to point b (m, in R)."""
    axis = np.asarray(b, float) - np.asarray(a, float)
    length = float(np.linalg.norm(axis))
    mesh = o3d.geometry.TriangleMesh.create_cylinder(radius=radius_m, height=max(length, 1e-4),
                                                     resolution=16, split=1)
    z = axis / max(length, 1e-12)
    # Rotation taking +z to the axis (Rodrigues).
    v = np.cross([0.0, 0.0, 1.0], z)
    c = float(z[2])
    if np.linalg.norm(v) < 1e-9:
        rot = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        rot = np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))
    mesh.rotate(rot, center=np.zeros(3))
    mesh.translate((np.asarray(a, float) + np.asarray(b, float)) / 2.0)
    return mesh


def nominal_limb_points(spec: RoverSpec) -> np.ndarray:
    """Joint positions of each limb in the nominal pose, in R (m).

    Returns:
        (4, 4, 3): per limb (1..4 at rows 0..3) the hip, knee, ankle and wheel centre.
        The wheel contact is at ``(footprint_x, footprint_y, contact_z_nominal_m)``; the
        wheel centre one wheel radius above it, the ankle one steering link above that, and
        the knee is bent upwards and outwards in the vertical plane through hip and ankle.
    """
    out = np.zeros((4, 4, 3))
    for i in range(4):
        hip = spec.hip_array[i]
        fx, fy = spec.footprint_array[i]
        wheel = np.array([fx, fy, spec.contact_z_nominal_m + spec.wheel_radius_m])
        ankle = wheel + np.array([0.0, 0.0, spec.steering_link_m])
        d = ankle - hip
        dist = float(np.linalg.norm(d))
        l1, l2 = spec.upper_link_m, spec.lower_link_m
        dist_c = min(dist, l1 + l2 - 1e-6)
        # Distance along hip->ankle to the knee's foot point, and the knee's offset.
        a = (l1 * l1 - l2 * l2 + dist_c * dist_c) / (2.0 * dist_c)
        h = float(np.sqrt(max(l1 * l1 - a * a, 0.0)))
        u = d / dist
        horiz = np.array([d[0], d[1], 0.0])
        horiz = horiz / max(float(np.linalg.norm(horiz)), 1e-12)
        # In-plane normal to u pointing up and outwards.
        perp = np.cross(np.cross(u, horiz), u)
        if perp[2] < 0:
            perp = -perp
        perp = perp / max(float(np.linalg.norm(perp)), 1e-12)
        knee = hip + a * u + h * perp
        out[i] = np.stack([hip, knee, ankle, wheel])
    return out


def rover_body_mesh(spec: RoverSpec, margin_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The rover's body in its nominal pose as one triangle mesh in R.

    Args:
        spec: Rover geometry.
        margin_m: Grow every shape by this much (m), so a mask built from it also covers
            small deviations from the nominal pose.

    Returns:
        ``(vertices (V, 3) float64 in R, triangles (T, 3) int32)``.
    """
    sx, sy, sz = (s + 2.0 * margin_m for s in spec.chassis_size_m)
    mesh = o3d.geometry.TriangleMesh.create_box(sx, sy, sz)
    mesh.translate((-sx / 2.0, -sy / 2.0, -sz / 2.0))
    link_r = spec.limb_link_radius_m + margin_m
    for i, (hip, knee, ankle, wheel) in enumerate(nominal_limb_points(spec)):
        mesh += _cylinder(hip, knee, link_r)
        mesh += _cylinder(knee, ankle, link_r)
        mesh += _cylinder(ankle, wheel, link_r)
        half_w = spec.wheel_width_m / 2.0
        y_axis = np.array([0.0, 1.0, 0.0])
        mesh += _cylinder(wheel - half_w * y_axis, wheel + half_w * y_axis,
                          spec.wheel_radius_m + margin_m)
        # The hub sits on the inner side (towards the chassis centre line).
        inner = -np.sign(spec.footprint_array[i, 1]) * y_axis
        hub_a = wheel + half_w * inner
        mesh += _cylinder(hub_a, hub_a + spec.hub_length_m * inner, spec.hub_radius_m + margin_m)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.triangles, dtype=np.int32)
