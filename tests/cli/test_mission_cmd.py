import pytest

from server.autonomy.errors import InvalidInput
from server.cli.main import build_parser, run
from server.cli.mission_cmd import config_from_args, parse_goal


def test_args_map_onto_mission_config() -> None:
    args = build_parser().parse_args(
        ["mission", "run", "--site", "3", "--seed", "7", "--goal", "10,12.5", "--goal", "20,20",
         "--modes", "1", "--map", "local", "--localizer", "truth", "--no-recovery",
         "--plan-budget", "time"])
    cfg = config_from_args(args)
    assert cfg.plan_budget == "time"
    assert (cfg.site_id, cfg.seed, cfg.modes, cfg.map_kind, cfg.localizer) == (3, 7, 1, "local",
                                                                               "truth")
    assert cfg.goals == [(10.0, 12.5), (20.0, 20.0)] and cfg.recovery is False
    assert cfg.operator_interventions is True  # --no-recovery: the paper's semantics
    default = config_from_args(build_parser().parse_args(["mission", "run", "--site", "1"]))
    assert default.goals is None and default.plan_budget == "motions"
    assert default.recovery is True and default.operator_interventions is False


def test_interventions_follow_recovery_unless_told() -> None:
    def cfg(*extra: str) -> tuple[bool, bool]:
        c = config_from_args(build_parser().parse_args(["mission", "run", "--site", "2", *extra]))
        return c.recovery, c.operator_interventions

    assert cfg("--no-recovery") == (False, True)
    assert cfg("--no-recovery", "--no-interventions") == (False, False)
    assert cfg("--recovery", "--interventions") == (True, True)
    assert cfg() == (True, False)


def test_bad_goal_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InvalidInput, match="x,y"):
        parse_goal("10;12")
    assert run(["mission", "run", "--site", "1", "--goal", "oops"]) == 2
    assert "--goal takes x,y" in capsys.readouterr().err
    assert run(["mission", "run", "--site", "1", "--goal", "90,5"]) == 2  # outside 40 m site
