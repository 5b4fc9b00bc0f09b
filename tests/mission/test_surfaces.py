"""Every surface that offers a plan or mission option takes its default and its choices
from the mission model (``PlanOptions``, ``MissionConfig``): the engine's Planner, the API
schemas and the manager, the CLI commands, the console's widgets and the campaign specs."""

from __future__ import annotations

import argparse
import inspect
from dataclasses import fields
from types import SimpleNamespace
from typing import Any

import pytest

from server.mission.config import LOCALIZERS, MAP_KINDS, MissionConfig
from server.mission.plan_options import (
    MODE_COSTS,
    MODES,
    PLAN_BUDGETS,
    PLANNERS,
    SINGLE_MODES,
    PlanOptions,
    planner_budget,
)

PLAN = PlanOptions()
PLAN_CHOICES: dict[str, tuple[Any, ...]] = {"planner": PLANNERS, "plan_budget": PLAN_BUDGETS,
                                            "modes": MODES, "single_mode": SINGLE_MODES,
                                            "mode_cost": MODE_COSTS}
MISSION_CHOICES: dict[str, tuple[Any, ...]] = {**PLAN_CHOICES, "map_kind": MAP_KINDS,
                                               "localizer": LOCALIZERS}
MISSION = MissionConfig(site_id=1)


def mission_default(name: str) -> Any:
    """The model's default of a mission option (stop_at_first is plan_stop_at_first there)."""
    return getattr(MISSION, "plan_stop_at_first" if name == "stop_at_first" else name)


def test_the_mission_config_takes_its_plan_defaults_from_plan_options() -> None:
    assert MISSION.plan_options() == PLAN
    assert PLAN.single_mode == "active" and PLAN.plan_budget == "motions"
    assert PLANNERS[0] == PLAN.planner == "abitstar"
    assert MODE_COSTS[0] == PLAN.mode_cost == MISSION.mode_cost == "fixed"


def test_a_budget_means_the_same_everywhere() -> None:
    assert planner_budget(5.0, "motions") == (50.0, 1000)
    assert planner_budget(1.5, "time") == (1.5, None)
    assert PLAN.budget() == planner_budget(PLAN.plan_time_s, PLAN.plan_budget)
    with pytest.raises(Exception, match="plan_budget"):
        planner_budget(1.0, "seconds")


def test_the_planner_defaults_are_the_models() -> None:
    from server.autonomy.planner import PLANNER_NAMES, Planner
    from server.autonomy.planner.motion import MotionChecker
    from server.autonomy.planner.sampler import StateValidity

    sig = inspect.signature(Planner.plan).parameters
    assert sig["planner"].default == PLAN.planner and sig["modes"].default == PLAN.modes
    assert sig["single_mode"].default == PLAN.single_mode
    assert sig["mode_costs"].default is None  # None is "fixed": the spec's active factor
    for cls in (MotionChecker, StateValidity):
        assert inspect.signature(cls).parameters["single_mode"].default == PLAN.single_mode
    assert PLANNER_NAMES == PLANNERS


def _schema_choices(model: Any, name: str) -> tuple[Any, ...] | None:
    prop = model.model_json_schema()["properties"][name]
    enum = prop.get("enum") or next((a.get("enum") for a in prop.get("anyOf", []) if "enum" in a),
                                    None)
    return None if enum is None else tuple(enum)


def test_the_api_schemas_derive_from_the_model() -> None:
    from server.api.mission_state import MissionOptionsSpec
    from server.api.schemas import ExecuteOptions, MissionOptions, PlanOptionsModel, PlanRequest

    for model in (PlanOptionsModel, PlanRequest, MissionOptions, ExecuteOptions):
        for name, choices in (MISSION_CHOICES if model is not PlanRequest and model is not
                              PlanOptionsModel else PLAN_CHOICES).items():
            assert model.model_fields[name].default == mission_default(name), (model, name)
            assert _schema_choices(model, name) == choices, (model, name)
        assert model.model_fields["plan_time_s"].default == PLAN.plan_time_s
        assert model.model_fields["stop_at_first"].default == PLAN.stop_at_first
    assert PlanRequest(goals=[{"x": 1.0, "y": 1.0}]).plan_options() == PLAN  # type: ignore[list-item]
    for name in ("recovery", "max_sim_s"):
        assert MissionOptions.model_fields[name].default == getattr(MISSION, name)
    spec = MissionOptionsSpec()
    assert spec.plan_options() == PLAN
    for f in fields(MissionOptionsSpec):
        if f.name != "seed":
            assert getattr(spec, f.name) == mission_default(f.name), f.name
    assert MissionOptionsSpec(**MissionOptions().model_dump()) == spec


def _actions(argv: list[str]) -> dict[str, argparse.Action]:
    """The argparse actions of the sub-command ``argv`` names, by dest."""
    from server.cli.main import build_parser

    parser = build_parser()
    for word in argv:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[word]
    return {a.dest: a for a in parser._actions}


CLI_NAMES = {"planner": "planner", "plan_time": "plan_time_s", "plan_budget": "plan_budget",
             "modes": "modes", "single_mode": "single_mode", "stop_at_first": "stop_at_first",
             "mode_cost": "mode_cost"}


@pytest.mark.parametrize("argv", [["mission", "run"], ["plan"]])
def test_the_cli_plan_options_derive_from_the_model(argv: list[str]) -> None:
    acts = _actions(argv)
    for dest, name in CLI_NAMES.items():
        assert acts[dest].default == mission_default(name), (argv, dest)
        if name in PLAN_CHOICES:
            assert tuple(acts[dest].choices or ()) == PLAN_CHOICES[name], (argv, dest)


def test_the_mission_cli_options_derive_from_the_model() -> None:
    for argv in (["mission", "run"], ["bench", "mission"]):
        acts = _actions(argv)
        assert acts["map_kind"].default == MISSION.map_kind
        assert tuple(acts["map_kind"].choices) == MAP_KINDS
        assert acts["localizer"].default == MISSION.localizer
        assert tuple(acts["localizer"].choices) == LOCALIZERS
        assert acts["plan_time"].default == PLAN.plan_time_s
        assert tuple(acts["plan_budget"].choices) == PLAN_BUDGETS
    acts = _actions(["mission", "run"])
    for dest, name in (("recovery", "recovery"), ("max_sim", "max_sim_s"), ("seed", "seed"),
                       ("size", "size_m")):
        assert acts[dest].default == getattr(MISSION, name), dest


def test_the_campaign_spec_derives_from_the_model() -> None:
    from server.campaign.spec import CELL_MODES, CellSpec, TrialDefaults
    from server.campaign.trials import TrialConfig

    d = TrialDefaults()
    for name in ("size_m", "localizer", "planner", "plan_time_s", "plan_budget", "max_sim_s",
                 "recovery"):
        assert getattr(d, name) == getattr(MISSION, name), name
    for name, choices in (("localizer", LOCALIZERS), ("planner", PLANNERS),
                          ("plan_budget", PLAN_BUDGETS)):
        assert _schema_choices(TrialDefaults, name) == choices, name
    cell = CellSpec(site="a", trials=1)
    assert cell.map == MISSION.map_kind and cell.single_mode == MISSION.single_mode
    assert cell.mode_cost == MISSION.mode_cost
    assert cell.modes == CELL_MODES  # the one campaign default of its own (see CELL_MODES)
    for name, choices in (("map", MAP_KINDS), ("modes", MODES), ("single_mode", SINGLE_MODES),
                          ("mode_cost", MODE_COSTS)):
        assert _schema_choices(CellSpec, name) == choices, name
    assert TrialConfig.__dataclass_fields__["plan_budget"].default == MISSION.plan_budget
    assert TrialConfig.__dataclass_fields__["single_mode"].default == MISSION.single_mode
    assert TrialConfig.__dataclass_fields__["mode_cost"].default == MISSION.mode_cost


def test_the_console_widgets_derive_from_the_model() -> None:
    import viser

    from server.api.mission_state import MissionOptionsSpec
    from server.console._panel import ControlPanel
    from tests.console.conftest import free_port

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        settings = SimpleNamespace(plan_time_min_s=0.5, plan_time_max_s=30.0)
        panel = ControlPanel(server, SimpleNamespace(settings=settings))
        assert panel.plan_options() == PLAN
        assert panel.options() == MissionOptionsSpec()
        assert tuple(panel.planner.options) == PLANNERS
        assert tuple(panel.modes.options) == tuple(str(m) for m in MODES)
        assert tuple(panel.single_mode.options) == SINGLE_MODES
        assert tuple(panel.plan_budget.options) == PLAN_BUDGETS
        assert tuple(panel.mode_cost.options) == MODE_COSTS
        assert tuple(panel.map_kind.options) == MAP_KINDS
        assert tuple(panel.localizer.options) == LOCALIZERS
    finally:
        server.stop()
