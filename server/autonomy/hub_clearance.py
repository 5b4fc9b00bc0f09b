"""Wheel-hub clearance against the mapped terrain: the hub-snag test of the motion checker.

Each wheel carries its hub on the inner side (towards the chassis centre line): a cylinder of
``RoverSpec.hub_radius_m`` on the wheel's axle, from half a wheel width to half a wheel width
plus ``RoverSpec.hub_length_m`` inboard of the wheel's mid-plane (``server/sim/urdf.py``).
The settle models a wheel as a sphere of the wheel radius and never looks at the hub, so a
pose with a ledge, a nodule or a rising side slope just inboard of a wheel settles fine while
the simulated hub rubs or snags on it: the conservatism report's most common false accept
(docs/conservatism.md).

The test probes the hub's axis at ``HUB_PROBE_FRACTIONS`` of its length with spheres of the
hub radius: a pose fails when any probe's ESDF clearance (distance minus hub radius) is below
``RoverSpec.hub_clearance_m`` (calibrated on tuning seeds; ``-inf`` turns the test off).
The axle is R's y axis: tilted with the settled chassis when the pose is driven with locked
limbs (passive), level when it is driven in active suspension (the controller levels roll
and pitch, ``server/autonomy/mobility.py``), turned by the pose's yaw. Wheels are taken
unsteered: on a turn on the spot the hubs swing with the steering, which is not modelled.

``hub_touch_reference`` is the numpy reference of the compiled test in
``planner/motion_kernel.py`` (``hub_touch``), same numbers and order. Frames: G, R; metres.
"""

from __future__ import annotations

import numpy as np

from server.autonomy.rover_spec import RoverSpec
from server.autonomy.sdf_lookup import SdfLookup
from server.autonomy.settle_types import MODE_ACTIVE

HUB_PROBE_FRACTIONS: tuple[float, ...] = (0.25, 0.75)
"""Where along the hub's length (0: its outer face at the wheel, 1: its inner end) the probe
spheres sit."""


def hub_offsets_m(spec: RoverSpec) -> np.ndarray:
    """(4, P) signed offsets (m) along R's y of each wheel's probes from its wheel centre
    (P = ``len(HUB_PROBE_FRACTIONS)``; inner side: towards y = 0)."""
    fy = spec.footprint_array[:, 1]
    inner = np.where(fy > 0, -1.0, 1.0)
    along = spec.wheel_width_m / 2.0 + spec.hub_length_m * np.asarray(HUB_PROBE_FRACTIONS)
    return inner[:, None] * along[None, :]


def axle_directions(rot: np.ndarray, yaw: np.ndarray, driven: np.ndarray) -> np.ndarray:
    """(K, 3) unit axle directions in G: R's y axis of the settled rotation ``rot`` (K, 3, 3)
    for passive poses, the level one of ``yaw`` (K,) for poses driven in active suspension."""
    level = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)], axis=1)
    tilted = rot[:, :, 1]
    return np.where((np.asarray(driven) == MODE_ACTIVE)[:, None], level, tilted)


def hub_probe_points(centres: np.ndarray, axle: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(K, 4, P, 3) probe centres in G from wheel centres (K, 4, 3), axles (K, 3) and
    ``hub_offsets_m`` (4, P)."""
    return centres[:, :, None, :] + offsets[None, :, :, None] * axle[:, None, None, :]


def hub_clearances(lookup: SdfLookup, centres: np.ndarray, rot: np.ndarray, yaw: np.ndarray,
                   driven: np.ndarray, spec: RoverSpec) -> np.ndarray:
    """(K, 4, P) ESDF clearance (m) of each hub probe sphere at K settled poses."""
    pts = hub_probe_points(centres, axle_directions(rot, yaw, driven), hub_offsets_m(spec))
    d = np.asarray(lookup.distance(pts.reshape(-1, 3)), dtype=float).reshape(pts.shape[:-1])
    return d - spec.hub_radius_m


def hub_touch_reference(lookup: SdfLookup, centres: np.ndarray, rot: np.ndarray, yaw: np.ndarray,
                        driven: np.ndarray, spec: RoverSpec) -> int:
    """First pose (in driving order) where a hub probe's clearance is below
    ``spec.hub_clearance_m``, or -1 (always -1 with the test off, ``-inf``)."""
    if not np.isfinite(spec.hub_clearance_m) or len(yaw) == 0:
        return -1
    bad = (hub_clearances(lookup, centres, rot, yaw, driven, spec) < spec.hub_clearance_m).any(axis=(1, 2))
    hits = np.flatnonzero(bad)
    return int(hits[0]) if hits.size else -1
