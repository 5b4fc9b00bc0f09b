"""The compiled motion verdicts against the reference checker (``motion_equivalence``)."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.planner.motion import MotionChecker
from server.autonomy.planner.motion_equivalence import compare, random_motions
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.autonomy.settle import Settler
from server.autonomy.terrain_map import TerrainMap
from tests.autonomy.terrain_fixtures import undercut_map


@pytest.mark.parametrize(("modes", "single"), [(2, "passive"), (1, "passive"), (1, "active")])
def test_verdicts_equal_the_reference_on_random_motions(bumpy_map: TerrainMap, modes: int, single: str) -> None:
    checker = MotionChecker(Settler(bumpy_map, DEFAULT_SPEC), modes, single_mode=single)
    starts, ends = random_motions(checker, 150, seed=11, max_length_m=3.0)
    out = compare(checker, starts, ends)
    assert out.motions == 150
    assert 5 <= out.reference_valid <= 140  # both outcomes are exercised
    assert out.false_accepts == [] and out.false_rejects == []
    assert out.max_cost_error < 1e-9


def test_overhang_motions_agree_and_are_rejected_one_way() -> None:
    checker = MotionChecker(Settler(undercut_map(), DEFAULT_SPEC), 2)
    into, out_of = ((2.0, 4.0, 0.0), (5.0, 4.0, 0.0)), ((5.0, 4.0, np.pi), (2.0, 4.0, np.pi))
    fwd = checker.verdict(*into)
    ref = checker.check_reference(*into)
    assert (fwd[0], ref.valid) == (False, False) and fwd[2] == ref.failure
    assert "overhang" in fwd[2]
    back = checker.verdict(*out_of)
    assert back[0] == checker.check_reference(*out_of).valid


def test_check_batch_equals_one_by_one(bumpy_map: TerrainMap) -> None:
    checker = MotionChecker(Settler(bumpy_map, DEFAULT_SPEC), 2)
    starts, ends = random_motions(checker, 60, seed=3, max_length_m=2.0)
    batch = checker.check_batch(starts, ends)
    one = [checker.verdict(tuple(a), tuple(b))[0] for a, b in zip(starts, ends, strict=True)]
    np.testing.assert_array_equal(batch, one)
    assert checker.motions_checked == 120
