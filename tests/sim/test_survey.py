"""Simulated tripod survey: sweep geometry, blind cone, noise, occlusion, determinism."""

from __future__ import annotations

import numpy as np

from server.autonomy.rover_spec import DEFAULT_SPEC
from server.sim.raycast import MeshRaycaster
from server.sim.survey import scan_directions, simulate_survey, station_layout


def _plane_with_box() -> tuple[np.ndarray, np.ndarray]:
    """Plane z=0 over [0, 10]^2 plus a closed 1 x 1 x 1 m box at x, y in [6, 7]."""
    v = [[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]]
    t = [[0, 1, 2], [0, 2, 3]]
    b = np.array([[x, y, z] for z in (0, 1) for y in (6, 7) for x in (6, 7)], float)
    faces = [[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
             [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]]
    verts = np.vstack([np.array(v, float), b])
    tris = np.vstack([np.array(t), np.array(faces) + 4])
    return verts, tris


def test_sweep_covers_fov_in_steps() -> None:
    s = DEFAULT_SPEC.survey
    d = scan_directions(s)
    assert len(d) == 1440 * 600
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6)
    el = np.rad2deg(np.arcsin(d[:, 2]))
    assert el.min() == np.float32(90 - s.vertical_fov_deg / 2)
    assert el.max() < 90.0


def test_one_station_blind_cone_noise_and_shadow() -> None:
    v, t = _plane_with_box()
    o = np.array([[3.0, 3.0, DEFAULT_SPEC.survey.height_m]])
    scan = simulate_survey(v, t, 10.0, stations=o, seed=4)
    assert scan.rays_cast == 1440 * 600
    p = scan.points.astype(np.float64)
    ground = p[np.abs(p[:, 2]) < 0.05]
    r_xy = np.linalg.norm(ground[:, :2] - o[0, :2], axis=1)
    # No return inside the blind cone under the tripod: r < h / tan(60 deg).
    assert r_xy.min() > 1.5 / np.tan(np.deg2rad(60)) - 0.02
    # Range noise: the heights of ground returns scatter by ~4 mm x sin(elevation).
    rng_m = np.linalg.norm(ground - o[0], axis=1)
    sin_el = 1.5 / rng_m
    assert 0.003 < np.std(ground[:, 2] / sin_el) < 0.005
    # The box shadows the ground behind it, seen from the station (along +x+y).
    behind = np.all((ground[:, :2] > 7.3) & (ground[:, :2] < 8.0), axis=1)
    beside = np.all((ground[:, :2] > [7.3, 3.0]) & (ground[:, :2] < [8.0, 3.7]), axis=1)
    assert behind.sum() == 0 and beside.sum() > 100
    again = simulate_survey(v, t, 10.0, stations=o, seed=4)
    assert np.array_equal(again.points, scan.points)


def test_station_layout_is_seeded_grid_on_the_ground() -> None:
    v, t = _plane_with_box()
    rc = MeshRaycaster(v, t)
    a = station_layout(rc, 10.0, 5.0, spacing_m=4.0, seed=1)
    b = station_layout(rc, 10.0, 5.0, spacing_m=4.0, seed=1)
    c = station_layout(rc, 10.0, 5.0, spacing_m=4.0, seed=2)
    assert a.shape == (9, 3) and np.array_equal(a, b) and not np.array_equal(a, c)
    on_box = np.all((a[:, :2] > 6) & (a[:, :2] < 7), axis=1)
    assert np.allclose(a[~on_box, 2], DEFAULT_SPEC.survey.height_m)


def test_stations_keep_clear_of_mission_points() -> None:
    v = np.array([[0, 0, 0], [20, 0, 0], [20, 20, 0], [0, 20, 0]], float)
    rc = MeshRaycaster(v, np.array([[0, 1, 2], [0, 2, 3]]))
    free = station_layout(rc, 20.0, 10.0, spacing_m=10.0, seed=1)
    keep = free[:2, :2] + 0.3  # right beside two tripods
    moved = station_layout(rc, 20.0, 10.0, spacing_m=10.0, seed=1, keep_clear_xy=keep)
    d = np.linalg.norm(moved[:, None, :2] - keep[None], axis=2)
    assert d.min() >= 2.5 and len(moved) == len(free)
