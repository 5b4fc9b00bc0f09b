"""The rover's URDF, generated from RoverSpec (never hand-written, never a copied number).

Links per limb ``i`` (1..4): ``upper_i`` (hip bracket along the hip axis plus the upper link),
``lower_i``, ``ankle_i``, ``fork_i`` (vertical steering link with the hub on the inner side of
the wheel, the part that snags, paper V) and ``wheel_i``. Joints ``hip_pitch_i``,
``knee_pitch_i``, ``ankle_pitch_i`` (axes along R's y), ``steer_i`` (vertical) and
``wheel_i`` (continuous, along the fork's y). The base link ``chassis`` is frame R.
At zero angles the limb hangs straight down (see server/autonomy/limb_kinematics.py).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from server.autonomy.limb_kinematics import LimbLookupTable
from server.autonomy.rover_io import JOINT_NAMES
from server.autonomy.rover_spec import RoverSpec

WHEEL_RIM_SPHERES = 24
"""Collision spheres around each wheel's rim."""
LIMIT_MARGIN_RAD = 0.35
"""Joint limits extend this far beyond the angles the saturation envelope needs."""


def joint_name(limb: int, joint: int) -> str:
    """URDF joint name of joint ``joint`` (index into JOINT_NAMES) of limb index 0..3."""
    return f"{JOINT_NAMES[joint]}_{limb + 1}"


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (m * (sy * sy + sz * sz) / 12.0, m * (sx * sx + sz * sz) / 12.0,
            m * (sx * sx + sy * sy) / 12.0)


def _cyl_inertia_z(m: float, r: float, length: float) -> tuple[float, float, float]:
    """Principal inertia of a solid cylinder along z: (ixx, iyy, izz)."""
    side = m * (3.0 * r * r + length * length) / 12.0
    return side, side, 0.5 * m * r * r


def _inertial(m: float, xyz: tuple[float, float, float], inertia: tuple[float, float, float]) -> str:
    ix, iy, iz = (max(v, 1e-5) for v in inertia)
    return (
        f'<inertial><origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}"/><mass value="{m:.6f}"/>'
        f'<inertia ixx="{ix:.6g}" ixy="0" ixz="0" iyy="{iy:.6g}" iyz="0" izz="{iz:.6g}"/></inertial>'
    )


def _shape(geom: str, xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> str:
    origin = f'<origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}" rpy="{rpy[0]:.6f} {rpy[1]:.6f} {rpy[2]:.6f}"/>'
    return (f"<visual>{origin}<geometry>{geom}</geometry></visual>"
            f"<collision>{origin}<geometry>{geom}</geometry></collision>")


def _wheel_shapes(spec: RoverSpec) -> str:
    """Wheel: a cylinder to look at; for collisions a rim of spheres of the wheel's width.

    pybullet's convex-cylinder-against-triangle-mesh contacts cost ~2.5x more than spheres
    here (and creep on flat ground); a rim of WHEEL_RIM_SPHERES spheres of radius w/2 keeps
    the wheel's width (so the hub beside it stays exposed, paper V) with a 1.6 mm ripple.
    """
    visual = (f'<visual><origin xyz="0 0 0" rpy="{math.pi / 2:.6f} 0 0"/>'
              f"<geometry>{_cyl(spec.wheel_radius_m, spec.wheel_width_m)}</geometry></visual>")
    rs = spec.wheel_width_m / 2.0
    rr = spec.wheel_radius_m - rs
    coll = []
    for k in range(WHEEL_RIM_SPHERES):
        a = 2.0 * math.pi * k / WHEEL_RIM_SPHERES
        coll.append(f'<collision><origin xyz="{rr * math.cos(a):.6f} 0 {rr * math.sin(a):.6f}"/>'
                    f'<geometry><sphere radius="{rs:.6f}"/></geometry></collision>')
    return visual + "".join(coll)


def _cyl(r: float, length: float) -> str:
    return f'<cylinder radius="{r:.6f}" length="{length:.6f}"/>'


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, float, float],
           axis: tuple[float, float, float], limits: tuple[float, float] | None,
           effort: float, velocity: float) -> str:
    lim = ""
    if limits is not None:
        lim = (f'<limit lower="{limits[0]:.6f}" upper="{limits[1]:.6f}" '
               f'effort="{effort:.3f}" velocity="{velocity:.3f}"/>')
    else:
        lim = f'<limit effort="{effort:.3f}" velocity="{velocity:.3f}"/>'
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}"/>'
        f'<axis xyz="{axis[0]:g} {axis[1]:g} {axis[2]:g}"/>{lim}'
        '<dynamics damping="0.0" friction="0.0"/></joint>'
    )


def limb_joint_limits(spec: RoverSpec) -> np.ndarray:
    """(4, 3, 2) lower/upper limits of hip, knee, ankle (rad) covering the saturation envelope."""
    table = LimbLookupTable.build(spec)
    lo = table.q_rad.min(axis=1) - LIMIT_MARGIN_RAD
    hi = table.q_rad.max(axis=1) + LIMIT_MARGIN_RAD
    return np.stack([lo, hi], axis=-1)


def rover_urdf(spec: RoverSpec) -> str:
    """The URDF text of the rover described by ``spec``."""
    m_bracket, m_upper, m_lower, m_ankle, m_fork, m_wheel = spec.limb_link_masses_kg
    sx, sy, sz = spec.chassis_size_m
    link_r = spec.limb_link_radius_m
    parts = ['<?xml version="1.0"?>', '<robot name="europa_rover">']
    box = f'<box size="{sx:.6f} {sy:.6f} {sz:.6f}"/>'
    parts.append(
        '<link name="chassis">'
        + _inertial(spec.chassis_mass_kg, (0.0, 0.0, 0.0), _box_inertia(spec.chassis_mass_kg, sx, sy, sz))
        + _shape(box, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        + "</link>"
    )
    limits = limb_joint_limits(spec)
    half_pi = math.pi / 2.0
    for i in range(4):
        n = i + 1
        hx, hy, hz = spec.hip_array[i]
        fy = spec.footprint_array[i, 1]
        off = fy - hy  # hip bracket length along R's y (signed)
        inner = -1.0 if fy > 0 else 1.0
        # Upper link: bracket along the hip axis, then the link hanging down at y = off.
        l1, l2, ls = spec.upper_link_m, spec.lower_link_m, spec.steering_link_m
        m_up = m_bracket + m_upper
        com_up = (0.0, off * m_bracket / m_up * 0.5 + off * m_upper / m_up, -0.5 * l1 * m_upper / m_up)
        parts.append(
            f'<link name="upper_{n}">'
            + _inertial(m_up, com_up, _cyl_inertia_z(m_up, link_r, l1))
            + _shape(_cyl(link_r, abs(off)), (0.0, off / 2.0, 0.0), (half_pi, 0.0, 0.0))
            + _shape(_cyl(link_r, l1), (0.0, off, -l1 / 2.0), (0.0, 0.0, 0.0))
            + "</link>"
        )
        parts.append(
            f'<link name="lower_{n}">'
            + _inertial(m_lower, (0.0, 0.0, -l2 / 2.0), _cyl_inertia_z(m_lower, link_r, l2))
            + _shape(_cyl(link_r, l2), (0.0, 0.0, -l2 / 2.0), (0.0, 0.0, 0.0))
            + "</link>"
        )
        parts.append(
            f'<link name="ankle_{n}">'
            + _inertial(m_ankle, (0.0, 0.0, 0.0), _box_inertia(m_ankle, 0.06, 0.06, 0.06))
            + "</link>"
        )
        hub_y = inner * (spec.wheel_width_m / 2.0 + spec.hub_length_m / 2.0)
        parts.append(
            f'<link name="fork_{n}">'
            + _inertial(m_fork, (0.0, 0.5 * hub_y, -0.75 * ls), _cyl_inertia_z(m_fork, spec.hub_radius_m, ls))
            + _shape(_cyl(0.6 * link_r, ls), (0.0, 0.0, -ls / 2.0), (0.0, 0.0, 0.0))
            + _shape(_cyl(spec.hub_radius_m, spec.hub_length_m), (0.0, hub_y, -ls), (half_pi, 0.0, 0.0))
            + "</link>"
        )
        parts.append(
            f'<link name="wheel_{n}">'
            + _inertial(m_wheel, (0.0, 0.0, 0.0),
                        _rot_x_inertia(_cyl_inertia_z(m_wheel, spec.wheel_radius_m, spec.wheel_width_m)))
            + _wheel_shapes(spec)
            + "</link>"
        )
        lim = limits[i]
        parts.append(_joint(joint_name(i, 0), "revolute", "chassis", f"upper_{n}", (hx, hy, hz),
                            (0, 1, 0), (lim[0, 0], lim[0, 1]), spec.limb_torque_limit_nm,
                            spec.limb_speed_limit_rad_s))
        parts.append(_joint(joint_name(i, 1), "revolute", f"upper_{n}", f"lower_{n}", (0.0, off, -l1),
                            (0, 1, 0), (lim[1, 0], lim[1, 1]), spec.limb_torque_limit_nm,
                            spec.limb_speed_limit_rad_s))
        parts.append(_joint(joint_name(i, 2), "revolute", f"lower_{n}", f"ankle_{n}", (0.0, 0.0, -l2),
                            (0, 1, 0), (lim[2, 0], lim[2, 1]), spec.limb_torque_limit_nm,
                            spec.limb_speed_limit_rad_s))
        parts.append(_joint(joint_name(i, 3), "revolute", f"ankle_{n}", f"fork_{n}", (0.0, 0.0, 0.0),
                            (0, 0, 1), (-spec.steer_limit_rad, spec.steer_limit_rad),
                            spec.steer_torque_limit_nm, spec.steer_speed_limit_rad_s))
        parts.append(_joint(joint_name(i, 4), "continuous", f"fork_{n}", f"wheel_{n}", (0.0, 0.0, -ls),
                            (0, 1, 0), None, spec.wheel_torque_limit_nm, spec.wheel_speed_limit_rad_s))
    parts.append("</robot>")
    return "\n".join(parts)




def _rot_x_inertia(i: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal inertia of a z-axis cylinder turned onto the y axis."""
    return i[0], i[2], i[1]


def write_rover_urdf(spec: RoverSpec, directory: Path) -> Path:
    """Write the URDF into ``directory`` and return its path."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "europa_rover.urdf"
    path.write_text(rover_urdf(spec))
    return path
