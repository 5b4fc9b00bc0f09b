"""The mode-cost learner on synthetic drives with a known energy per metre."""

from __future__ import annotations

import numpy as np
import pytest

from server.autonomy.energy_model import (
    LEVELS,
    LearnConfig,
    Segments,
    class_at_level,
    classify,
    learn_mode_costs,
    run_segments,
)
from server.autonomy.errors import ModeCostModelError
from tests.autonomy.energy_model.synthetic import (
    J_PER_M,
    ROUGH_FACTOR,
    SLOPE_FACTOR,
    drive,
    feature_grid,
    rate,
)


def _segments(modes: tuple[int, ...] = (0, 1), runs: int = 2) -> Segments:
    grid = feature_grid()
    return Segments.concat([run_segments(drive(f"r{m}{y}{k}", m, y), grid)
                            for m in modes for y in (2.5, 7.5) for k in range(runs)])


def test_segments_leave_out_standing_and_sum_the_driven_energy() -> None:
    seg = run_segments(drive("a", 0, 2.5), feature_grid())
    assert seg.distance_m.sum() == pytest.approx(18.0, abs=1e-6)
    want = sum(rate(0, x, 2.5) * 0.05 for x in np.arange(1.025, 19.0, 0.05))
    assert seg.energy_j.sum() == pytest.approx(want, rel=1e-6)  # the 20 s at 50 W are not in it
    assert (seg.distance_m <= 1.0 + 0.05 + 1e-9).all() and (seg.mode == 0).all()


def test_the_learner_recovers_the_energy_per_metre_of_each_mode_and_class() -> None:
    model = learn_mode_costs(_segments(), provenance={"runs": ["synthetic"]})
    assert 2.2 < model.thresholds["slope_deg"] < 11.8  # the median splits the two halves
    assert 0.01 < model.thresholds["roughness_m"] < 0.05
    for c in model.classes:
        slope_hi, rough_hi = bool(c.code & 4), bool(c.code & 2)
        for mode, got in ((0, c.passive_j_per_m), (1, c.active_j_per_m)):
            want = J_PER_M[mode] * (SLOPE_FACTOR if slope_hi else 1) * (ROUGH_FACTOR if rough_hi else 1)
            assert got == pytest.approx(want, rel=0.02), (c.name, mode)
    # Nodules follow roughness here, so (rough-lo, nodule-hi) has no data: it takes level 2.
    levels = {c.code: (c.passive_level, c.active_level) for c in model.classes}
    assert levels[0b000] == (LEVELS, LEVELS) and levels[0b001] == (2, 2)
    overall = model.overall_j_per_m
    assert overall[1] / overall[0] == pytest.approx(4.0, rel=0.02)
    w = model.weights()
    assert w.min() == 1.0 and w[1, 0b111] == pytest.approx(4 * 1.5 * 1.25, rel=0.02)


def test_thin_classes_back_off_to_their_parent() -> None:
    seg = _segments()
    full = learn_mode_costs(seg)
    keep = ~((seg.mode == 1) & (classify(seg.features, full.threshold_array()) == 0b111))
    thin = Segments(seg.runs, seg.run[keep], seg.mode[keep], seg.distance_m[keep],
                    seg.energy_j[keep], seg.features[keep])
    model = learn_mode_costs(thin, config=LearnConfig(min_segments=8), thresholds=full.threshold_array())
    c = model.classes[0b111]
    assert c.active_level == 1  # no rough steep active driving: the steep class's estimate
    assert c.active_j_per_m == pytest.approx(400.0 * 1.5, rel=0.02)
    assert model.classes[0b111].passive_level == LEVELS
    rows = [r for r in model.support if r["mode"] == "active" and r["level"] == LEVELS and r["class"] == 0b111]
    assert rows == [] or not rows[0]["supported"]


def test_a_mode_without_enough_driving_is_refused_with_what_to_do() -> None:
    with pytest.raises(ModeCostModelError, match="too little active-mode driving"):
        learn_mode_costs(_segments(modes=(0,)))
    with pytest.raises(ModeCostModelError, match="runs"):
        learn_mode_costs(_segments(runs=1), config=LearnConfig(min_runs=3))


def test_class_levels_clear_the_dropped_bits() -> None:
    assert class_at_level(0b111, 3) == 0b111 and class_at_level(0b111, 2) == 0b110
    assert class_at_level(0b011, 1) == 0 and class_at_level(-1, 2) == -1
    with pytest.raises(ValueError, match="level"):
        class_at_level(1, 4)
