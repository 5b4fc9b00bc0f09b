import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.autonomy.errors import InvalidInput
from server.autonomy.metrics import (
    compute_trial_metrics,
    disengagement_rate_per_10m,
    energy_efficiency_kj_per_m,
    hotel_energy_kj,
    point_to_polyline_distance,
    rotational_distance,
    translational_distance,
    wheel_contact_rmse,
)
from server.autonomy.rover_spec import DEFAULT_SPEC

coords = st.floats(-50.0, 50.0, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(coords, coords, coords), min_size=2, max_size=30))
def test_distance_of_polyline_equals_its_length(pts: list[tuple[float, float, float]]) -> None:
    p = np.array(pts)
    length = sum(math.dist(a, b) for a, b in zip(pts[:-1], pts[1:], strict=True))
    assert translational_distance(p) == pytest.approx(length, rel=1e-9, abs=1e-9)
    # Subdividing every segment does not change d.
    mid = (p[:-1] + p[1:]) / 2
    fine = np.empty((2 * len(p) - 1, 3))
    fine[0::2], fine[1::2] = p, mid
    assert translational_distance(fine) == pytest.approx(length, rel=1e-9, abs=1e-9)


def test_distance_hand_computed() -> None:
    p = np.array([[0, 0, 0], [3, 4, 0], [3, 4, 2]], dtype=float)
    assert translational_distance(p) == pytest.approx(7.0)
    assert translational_distance(p[:1]) == 0.0


@settings(max_examples=100, deadline=None)
@given(st.floats(-6.0, 6.0, allow_nan=False), st.integers(3, 50))  # steps < pi
def test_pure_rotation_on_the_spot(dyaw: float, n: int) -> None:
    yaws = np.linspace(0.3, 0.3 + dyaw, n)
    pos = np.tile([[2.0, 1.0, 0.5]], (n, 1))
    c1 = DEFAULT_SPEC.footprint_array[0]
    assert translational_distance(pos) == 0.0
    assert rotational_distance(yaws, c1) == pytest.approx(abs(dyaw) * math.hypot(*c1), abs=1e-9)


def test_rotation_hand_computed_and_wrapping() -> None:
    # Wheel 1 at (0.55, 0.45): radius sqrt(0.505) = 0.710634 m.
    r = math.sqrt(0.55**2 + 0.45**2)
    # Left 90 deg then right 90 deg: 180 deg of wheel arc, not 0.
    yaws = np.deg2rad([0.0, 45.0, 90.0, 45.0, 0.0])
    assert rotational_distance(yaws, (0.55, 0.45)) == pytest.approx(math.pi * r)
    # Crossing +-pi counts the short way (10 deg), not 350 deg.
    assert rotational_distance(np.deg2rad([175.0, -175.0]), (0.55, 0.45)) == pytest.approx(
        math.radians(10.0) * r)
    # Per-sample contact positions: mean of consecutive radii.
    c = np.array([[1.0, 0.0], [0.0, 3.0]])
    assert rotational_distance(np.array([0.0, 1.0]), c) == pytest.approx(2.0)


def test_point_to_polyline() -> None:
    line = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0]], dtype=float)
    q = np.array([[5, 3, 0], [-4, 3, 0], [12, 5, 0], [10, 0, 1]], dtype=float)
    assert np.allclose(point_to_polyline_distance(q, line), [3.0, 5.0, 2.0, 1.0])
    assert np.allclose(point_to_polyline_distance(q[:1], line[:1]), [math.sqrt(34)])


def test_wheel_contact_rmse_hand_computed() -> None:
    # Planned: each wheel on a straight line along x at its own y, z = 0.
    xs = np.linspace(0.0, 5.0, 11)
    plan = np.zeros((11, 4, 3))
    for i, y in enumerate((1.0, -1.0, -1.0, 1.0)):
        plan[:, i, 0] = xs + (0.5 if i < 2 else -0.5)
        plan[:, i, 1] = y
    exe = plan[::2].copy()
    assert wheel_contact_rmse(plan, exe) == pytest.approx(0.0, abs=1e-12)
    # Wheel 4 rides 0.2 m high everywhere, the others exact: RMSE = sqrt(0.04 / 4) = 0.1.
    exe[:, 3, 2] += 0.2
    assert wheel_contact_rmse(plan, exe) == pytest.approx(0.1)
    # Same wheel only: wheel 1 moved onto wheel 4's track (1 m behind) is matched to its own
    # track x in [0.5, 5.5]; of its 6 samples at x = -0.5..4.5 only the first is off, by 1 m.
    exe2 = plan[::2].copy()
    exe2[:, 0, :] = plan[::2, 3, :]
    assert wheel_contact_rmse(plan, exe2) == pytest.approx(math.sqrt(1.0 / 24.0))


def test_rates_and_energy() -> None:
    assert disengagement_rate_per_10m(0, 0.0) == 0.0
    assert disengagement_rate_per_10m(3, 20.0) == pytest.approx(1.5)
    assert energy_efficiency_kj_per_m(50_000.0, 2.0) == pytest.approx(25.0)
    assert hotel_energy_kj(DEFAULT_SPEC, 100.0) == pytest.approx(88.0)
    with pytest.raises(InvalidInput, match="undefined"):
        disengagement_rate_per_10m(1, 0.0)
    with pytest.raises(InvalidInput):
        energy_efficiency_kj_per_m(float("nan"), 1.0)


def test_bad_inputs_are_rejected() -> None:
    with pytest.raises(InvalidInput, match=r"\(M, 2\) or \(M, 3\)"):
        translational_distance(np.zeros((3, 4)))
    with pytest.raises(InvalidInput, match="NaN"):
        translational_distance(np.array([[0.0, 0.0], [np.nan, 1.0]]))
    with pytest.raises(InvalidInput, match="shape"):
        wheel_contact_rmse(np.zeros((3, 3, 3)), np.zeros((3, 4, 3)))
    with pytest.raises(InvalidInput):
        rotational_distance(np.array([[0.0, 1.0]]), (0.5, 0.5))


def test_compute_trial_metrics() -> None:
    n = 101
    t = np.linspace(0.0, 100.0, n)
    pos = np.zeros((n, 3))
    pos[:, 0] = np.linspace(0.0, 10.0, n)
    yaws = np.zeros(n)
    yaws[50:] = math.pi / 2  # one quarter turn on the spot halfway
    contacts = np.repeat(pos[:, None, :], 4, axis=1)
    m = compute_trial_metrics(DEFAULT_SPEC, t, pos, yaws, contacts, contacts, 200_000.0,
                              failures=1, recoveries=2, raw_events=3, plan_time_s=1.5,
                              completed=True)
    assert m.distance_m == pytest.approx(10.0)
    assert m.rot_distance_m == pytest.approx(math.pi / 2 * math.hypot(0.55, 0.45))
    assert m.rmse_wheel_contact_m == pytest.approx(0.0, abs=1e-12)
    assert m.energy_kj_per_m == pytest.approx(20.0)
    assert m.hotel_kj == pytest.approx(88.0)
    assert m.disengagement_rate_per_10m == pytest.approx(1.0)
    assert m.time_to_goal_s == pytest.approx(100.0)
    d = m.to_dict()
    assert d["failures"] == 1 and d["recoveries"] == 2 and d["raw_events"] == 3
