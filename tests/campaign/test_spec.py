"""Campaign specs: validation, the built-ins, scaling and trial expansion."""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from dataclasses import replace

import pytest

from server.autonomy.errors import InvalidCampaignSpec
from server.autonomy.seeds import protocol_seed, seed_kind
from server.campaign.builtin import BUILTIN_SPECS
from server.campaign.spec import parse_spec
from server.campaign.spec_loader import load_spec
from server.campaign.trials import TrialConfig, expand_trials, seed_stream, trial_seed


def _minimal(**over: object) -> dict[str, object]:
    d: dict[str, object] = {
        "name": "t",
        "sites": [{"name": "a", "site_id": 1, "size_m": 12}],
        "cells": [{"site": "a", "trials": 2}],
    }
    d.update(over)
    return d


def test_table1_matches_the_paper_cells() -> None:
    spec = load_spec("table1")
    trials = expand_trials(spec)
    assert len(trials) == 76  # the paper's 38, each with recovery OFF and ON
    for recovery in (False, True):
        sel = [t for t in trials if t.recovery == recovery]
        cells = Counter((t.site_id, t.map_kind, t.goal_count, t.modes) for t in sel)
        assert cells == {
            (1, "global", "single", 1): 2,
            (1, "global", "single", 2): 2,
            (1, "local", "single", 1): 2,
            (2, "global", "single", 1): 9,
            (2, "global", "single", 2): 3,
            (3, "global", "single", 1): 13,
            (3, "global", "multi", 1): 7,
        }
        assert Counter(t.site_id for t in sel) == {1: 6, 2: 12, 3: 20}
    # OFF and ON of a cell ran the same seeds, all evaluation seeds
    key = lambda t: (t.site_id, t.map_kind, t.goal_count, t.modes, t.replicate)  # noqa: E731
    on = {key(t): t.seed for t in trials if t.recovery}
    assert on == {key(t): t.seed for t in trials if not t.recovery}
    assert all(seed_kind(t.seed) == "evaluation" for t in trials)
    assert {t.leg_m for t in trials} == {(6.0, 12.0)}


def test_smoke_has_three_short_trials_with_recovery_on_and_off() -> None:
    trials = expand_trials(load_spec("smoke"))
    assert len(trials) == 3
    assert {t.recovery for t in trials} == {True, False}
    assert all(t.size_m <= 16.0 and t.max_sim_s <= 300.0 for t in trials)


def test_yaml_and_json_files_load(tmp_path) -> None:
    y = tmp_path / "c.yaml"
    y.write_text("name: c\nsites: [{name: a, site_id: 2}]\ncells: [{site: a, modes: 2, trials: 3}]\n")
    j = tmp_path / "c.json"
    j.write_text(json.dumps(_minimal()))
    assert len(expand_trials(load_spec(y))) == 3
    assert expand_trials(load_spec(y))[0].modes == 2
    assert len(expand_trials(load_spec(j))) == 2


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (_minimal(cells=[{"site": "nowhere", "trials": 1}]), "names site 'nowhere'"),
        (_minimal(cells=[{"site": "a", "trials": 1, "modes": 3}]), "cells.0.modes"),
        (_minimal(cells=[{"site": "a", "trials": 1, "map": "orbital"}]), "cells.0.map"),
        (_minimal(cells=[{"site": "a", "trials": -1}]), "cells.0.trials"),
        (_minimal(cells=[{"site": "a", "trials": 0}]), "no trials"),
        (_minimal(cells=[{"site": "a", "trials": 1, "colour": "red"}]), "colour"),
        (_minimal(sites=[{"name": "a", "site_id": 4}]), "sites.0.site_id"),
        (_minimal(sites=[{"name": "a", "site_id": 1, "size_m": 500}]), "sites.0.size_m"),
        (_minimal(sites=[{"name": "a", "site_id": 1}, {"name": "a", "site_id": 2}]), "unique"),
        (
            _minimal(
                sites=[{"name": "a", "site_id": 1, "goal_sets": [[[1, 2]]]}],
                cells=[{"site": "a", "goals": "multi", "trials": 1}],
            ),
            "fewer than 2 goals",
        ),
        (_minimal(cells=[{"site": "a", "trials": 1, "recovery": []}]), "recovery list"),
        (_minimal(sites=[]), "sites"),
        ([1, 2], "mapping"),
    ],
)
def test_bad_specs_say_what_is_wrong(data: object, needle: str) -> None:
    with pytest.raises(InvalidCampaignSpec, match="(?s)" + needle.replace(".", r"\.")):
        parse_spec(data, "test")


def test_unknown_file_or_name_and_unparsable_file(tmp_path) -> None:
    with pytest.raises(InvalidCampaignSpec, match="neither a file nor a built-in"):
        load_spec("table9")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(InvalidCampaignSpec, match="does not parse"):
        load_spec(bad)


def test_duplicate_cells_need_names() -> None:
    cells = [{"site": "a", "trials": 1}, {"site": "a", "trials": 1}]
    with pytest.raises(InvalidCampaignSpec, match="distinct 'name'"):
        expand_trials(parse_spec(_minimal(cells=cells)))
    cells[1]["name"] = "again"
    assert len(expand_trials(parse_spec(_minimal(cells=cells)))) == 2


def test_seeds_are_deterministic_shared_across_cells_and_stable_under_scaling() -> None:
    spec = load_spec("table1")
    a = expand_trials(spec)
    b = expand_trials(load_spec("table1"))
    assert [t.seed for t in a] == [t.seed for t in b]
    # trial k of every cell on one site has the same seed; different sites and k differ
    site3 = [t for t in a if t.site_id == 3]
    by_k = {t.replicate: t.seed for t in site3 if t.goal_count == "single"}
    assert all(t.seed == by_k[t.replicate] for t in site3)
    assert len(set(by_k.values())) == len(by_k)
    assert trial_seed(spec.seed, "site1", 0) != trial_seed(spec.seed, "site2", 0)
    assert trial_seed(spec.seed, "site1", 0) != trial_seed(spec.seed + 1, "site1", 0)
    big = {t.trial_id: t.seed for t in expand_trials(spec.scaled(2.0))}
    assert len(big) == 152
    assert all(big[t.trial_id] == t.seed for t in a)


def test_scaling_keeps_one_trial_per_cell_and_rejects_bad_factors() -> None:
    spec = load_spec("table1")
    small = expand_trials(spec.scaled(0.1))
    cells = ["site1.global.single.m1", "site1.global.single.m2", "site1.local.single.m1",
             "site2.global.single.m1", "site2.global.single.m2", "site3.global.single.m1",
             "site3.global.multi.m1"]
    assert Counter(t.cell for t in small) == {f"{c}.{r}": 1 for c in cells
                                              for r in ("rec", "norec")}
    with pytest.raises(InvalidCampaignSpec, match="trials-scale"):
        spec.scaled(0.0)


def test_goal_sets_cycle_and_single_takes_the_first_goal() -> None:
    spec = parse_spec(
        _minimal(
            sites=[{"name": "a", "site_id": 1, "goal_sets": [[[1, 2], [3, 4]], [[5, 6], [7, 8]]]}],
            cells=[
                {"site": "a", "goals": "single", "trials": 3},
                {"site": "a", "goals": "multi", "trials": 2, "recovery": [True, False]},
            ],
        )
    )
    trials = expand_trials(spec)
    single = [t.goals for t in trials if t.goal_count == "single"]
    assert single == [((1.0, 2.0),), ((5.0, 6.0),), ((1.0, 2.0),)]
    multi = [t for t in trials if t.goal_count == "multi"]
    assert [t.recovery for t in multi] == [True, True, False, False]
    assert multi[1].goals == ((5.0, 6.0), (7.0, 8.0))


def test_trial_config_round_trips_and_fingerprint_ignores_wall_timeout() -> None:
    t = expand_trials(load_spec("smoke"))[0]
    back = TrialConfig.from_dict(json.loads(json.dumps(t.to_dict())))
    assert back == t
    d = t.to_dict()
    d["wall_timeout_s"] = 1.0
    assert TrialConfig.from_dict(d).fingerprint() == t.fingerprint()
    d["plan_time_s"] = 99.0
    assert TrialConfig.from_dict(d).fingerprint() != t.fingerprint()


def test_builtins_are_listed() -> None:
    assert set(BUILTIN_SPECS) == {"table1", "recovery", "smoke", "modecost-train", "modecost"}


def test_the_mode_cost_campaigns_learn_on_tuning_seeds_and_compare_on_evaluation_seeds() -> None:
    from server.autonomy.seeds import seed_kind
    from server.campaign.trials import expand_trials

    train = expand_trials(BUILTIN_SPECS["modecost-train"]())
    test = expand_trials(BUILTIN_SPECS["modecost"]())
    assert len(train) == 8 and {seed_kind(t.seed) for t in train} == {"tuning"}
    assert len(test) == 12 and {seed_kind(t.seed) for t in test} == {"evaluation"}
    assert {t.mode_cost for t in train} == {"fixed"}
    by_cell = {(t.site_id, t.modes, t.mode_cost): t.seed for t in test if t.replicate == 0}
    assert by_cell[(1, 1, "fixed")] == by_cell[(1, 2, "fixed")] == by_cell[(1, 2, "learned")]
    assert sum(t.cell.endswith("m2-learned.rec") for t in test) == 4


def test_the_documented_example_spec_is_valid_and_names_its_single_mode() -> None:
    import re
    from pathlib import Path

    import yaml

    from server.campaign.spec import parse_spec
    from server.campaign.trials import expand_trials

    text = (Path(__file__).resolve().parents[2] / "docs" / "campaign.md").read_text()
    block = re.search(r"```yaml\n(.*?)```", text, re.S)
    assert block is not None
    trials = expand_trials(parse_spec(yaml.safe_load(block.group(1)), "docs/campaign.md"))
    modes = {t.cell: (t.modes, t.single_mode) for t in trials}
    assert modes["s1.global.single.m1.rec"] == (1, "active")
    assert modes["s3.global.single.m1-passive.rec"] == (1, "passive")


def test_a_bad_single_mode_is_refused_with_its_field() -> None:
    from server.autonomy.errors import InvalidCampaignSpec
    from server.campaign.spec import parse_spec

    with pytest.raises(InvalidCampaignSpec, match="cells.0.single_mode"):
        parse_spec({"name": "x", "sites": [{"name": "a", "site_id": 1}],
                    "cells": [{"site": "a", "modes": 1, "single_mode": "both", "trials": 1}]})


def test_leg_range_reaches_the_trials_and_is_validated() -> None:
    spec = parse_spec(_minimal(sites=[{"name": "a", "site_id": 1, "size_m": 12, "leg_m": [3, 5]}]))
    assert {t.leg_m for t in expand_trials(spec)} == {(3.0, 5.0)}
    t = expand_trials(spec)[0]
    assert TrialConfig.from_dict(json.loads(json.dumps(t.to_dict()))) == t
    assert replace(t, leg_m=(3.0, 6.0)).fingerprint() != t.fingerprint()
    with pytest.raises(InvalidCampaignSpec, match=r"sites\.0\.leg_m"):
        parse_spec(_minimal(sites=[{"name": "a", "site_id": 1, "leg_m": [5, 3]}]))
    with pytest.raises(InvalidCampaignSpec, match="not both"):
        parse_spec(_minimal(sites=[{"name": "a", "site_id": 1, "leg_m": [3, 5],
                                    "goal_sets": [[[1, 2]]]}]))
    # Goals lie 2 m inside a 12 m site: no leg is longer than 8 * sqrt(2) = 11.3 m.
    parse_spec(_minimal(sites=[{"name": "a", "site_id": 1, "size_m": 12, "leg_m": [11, 20]}]))
    with pytest.raises(InvalidCampaignSpec, match=r"longest leg there is 11\.3 m"):
        parse_spec(_minimal(sites=[{"name": "a", "site_id": 1, "size_m": 12, "leg_m": [12, 20]}]))
    with pytest.raises(InvalidCampaignSpec, match="40 m site"):  # the defaults' size
        parse_spec(_minimal(sites=[{"name": "a", "site_id": 1, "leg_m": [60, 90]}]))


def test_fingerprint_without_legs_is_unchanged_by_the_leg_field() -> None:
    t = expand_trials(load_spec("smoke"))[0]
    d = t.to_dict()
    d.pop("leg_m")
    d.pop("wall_timeout_s")
    assert d.pop("plan_budget") == "motions"  # nor by plan_budget at its default
    assert d.pop("mode_cost") == "fixed"  # nor by mode_cost at its default
    assert t.fingerprint() == hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def test_trial_seeds_follow_the_seed_protocol() -> None:
    spec = load_spec("table1")
    t = expand_trials(spec)[0]
    assert t.seed == protocol_seed("evaluation", seed_stream(2021, t.site_name), t.replicate)
    assert seed_stream(2021, "site2") == "campaign/2021/site2"
    tuning = parse_spec(_minimal(seeds="tuning"))
    evaluation = parse_spec(_minimal())
    assert evaluation.seeds == "evaluation"  # a campaign reports: evaluation by default
    tune = [t.seed for t in expand_trials(tuning)]
    ev = [t.seed for t in expand_trials(evaluation)]
    assert {seed_kind(s) for s in tune} == {"tuning"} and {seed_kind(s) for s in ev} == {
        "evaluation"}
    assert not set(tune) & set(ev)
    assert {seed_kind(t.seed) for t in expand_trials(load_spec("smoke"))} == {"tuning"}
    with pytest.raises(InvalidCampaignSpec, match="seeds"):
        parse_spec(_minimal(seeds="handpicked"))
