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
    default = config_from_args(build_parser().parse_args(["mission", "run", "--site", "1"]))
    assert default.goals is None and default.plan_budget == "motions"


def test_bad_goal_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InvalidInput, match="x,y"):
        parse_goal("10;12")
    assert run(["mission", "run", "--site", "1", "--goal", "oops"]) == 2
    assert "--goal takes x,y" in capsys.readouterr().err
    assert run(["mission", "run", "--site", "1", "--goal", "90,5"]) == 2  # outside 40 m site
