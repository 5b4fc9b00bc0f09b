"""``rover bench api-plan``: its goal drawing and its command line (the run itself is a benchmark)."""

from __future__ import annotations

import numpy as np

from server.autonomy.seeds import protocol_seed
from server.cli.bench_api_plan_cmd import STREAM, draw_goals
from server.cli.main import build_parser
from server.sim.sites.generate import generate_site
from server.sim.sites.goals import pick_goals


def test_goals_are_the_campaign_drawing_on_protocol_seeds() -> None:
    site = generate_site(2, 0, 24.0)
    goals = draw_goals(site, "evaluation", 3, 8.0, 15.0)
    assert goals == draw_goals(site, "evaluation", 3, 8.0, 15.0)  # deterministic
    seed1 = protocol_seed("evaluation", STREAM.format(site=2), 1)
    assert seed1 >= 2**31  # an evaluation seed
    assert goals[1] == pick_goals(site, np.random.default_rng(seed1), 1, 8.0, 15.0)[0]
    assert draw_goals(site, "tuning", 3, 8.0, 15.0) != goals  # disjoint streams
    assert site.mission is not None
    sx, sy = site.mission.start[:2]
    for gx, gy in goals:
        assert 8.0 <= np.hypot(gx - sx, gy - sy) <= 15.0 + 1e-6


def test_command_line_defaults() -> None:
    args = build_parser().parse_args(["bench", "api-plan", "--skip", "api"])
    assert (args.sites, args.goals, args.seeds_kind, args.size_m) == ("2,3", 10, "evaluation", 40.0)
    assert args.skip == ["api"] and (args.leg_min_m, args.leg_max_m) == (8.0, 15.0)
