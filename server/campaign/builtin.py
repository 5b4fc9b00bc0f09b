"""Built-in campaign specs: ``table1`` (the paper's 38 trials, recovery OFF and ON),
``recovery`` (table1's site-3 single-goal trials without and with recovery) and ``smoke``
(3 short trials, on tuning seeds: CI is not an evaluation).

``table1`` has exactly the cells and trial counts of the paper's Table I, each cell run with
recovery OFF (the paper's system had none) and ON (ours), on the same evaluation seeds:

========  =================  =================  =================  ================
site      global single 1m   global single 2m   global multi 1m    local single 1m
========  =================  =================  =================  ================
1         2                  2                  0                  2
2         9                  3                  0                  0
3         13                 0                  7                  0
========  =================  =================  =================  ================

The paper gave the planner 45-120 s per plan on the robot; here each plan gets
``plan_time_s`` (s); 38 trials took 36-55 min on two cores, so the 76 of OFF and ON take
about twice that.

Goals: the paper's 38 trials drove 435.3 m, 11.5 m per trial, and its longest (a site-3
multiple-goal trial) 31.0 m. The sites' suggested legs are 10-25 m, and two of them made
41-82 m trials. So each trial draws its goals with straight-line legs of ``TABLE1_LEG_M``
from its site's start (``server.sim.sites.goals``): a single-goal trial drives one such leg,
a multiple-goal trial two.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

from server.campaign.spec import CampaignSpec, parse_spec

TABLE1_LEG_M = (6.0, 12.0)
"""Straight-line goal leg range of the table1 trials (m)."""


def table1_spec() -> CampaignSpec:
    """The paper's Table I campaign: 3 sites, 38 trials, each run with recovery OFF (the
    paper's system) and ON (ours): 76 trials on evaluation seeds."""
    cells: list[dict[str, object]] = [
        {"site": "site1", "map": "global", "goals": "single", "modes": 1, "trials": 2},
        {"site": "site1", "map": "global", "goals": "single", "modes": 2, "trials": 2},
        {"site": "site1", "map": "local", "goals": "single", "modes": 1, "trials": 2},
        {"site": "site2", "map": "global", "goals": "single", "modes": 1, "trials": 9},
        {"site": "site2", "map": "global", "goals": "single", "modes": 2, "trials": 3},
        {"site": "site3", "map": "global", "goals": "single", "modes": 1, "trials": 13},
        {"site": "site3", "map": "global", "goals": "multi", "modes": 1, "trials": 7,
         "max_sim_s": 900.0, "wall_timeout_s": 1200.0},
    ]
    return parse_spec(
        {
            "name": "table1",
            "seed": 2021,
            "seeds": "evaluation",
            "description": "Paper Table I: 38 trials over 3 sites (global/local, 1/2 modes), "
                           "each with recovery OFF and ON.",
            "defaults": {
                "size_m": 40.0,
                "localizer": "slam",
                "planner": "abitstar",
                "plan_time_s": 5.0,
                "max_sim_s": 600.0,  # a 12 m leg takes 2-3 min at 0.1 m/s
                "wall_timeout_s": 900.0,
                "recovery": True,
            },
            "sites": [
                {"name": "site1", "site_id": 1, "leg_m": list(TABLE1_LEG_M)},
                {"name": "site2", "site_id": 2, "leg_m": list(TABLE1_LEG_M)},
                {"name": "site3", "site_id": 3, "leg_m": list(TABLE1_LEG_M)},
            ],
            "cells": [{**c, "recovery": [False, True]} for c in cells],
        },
        "table1 (built-in)",
    )


def smoke_spec() -> CampaignSpec:
    """Three short trials on a small benign site, for CI: finishes in a couple of minutes."""
    return parse_spec(
        {
            "name": "smoke",
            "seed": 1,
            "seeds": "tuning",
            "description": "CI smoke: 3 short single-goal trials on a 16 m benign site.",
            "defaults": {
                "size_m": 16.0,
                "localizer": "truth",
                "planner": "abitstar",
                "plan_time_s": 1.0,
                "max_sim_s": 150.0,  # the ~9 m goal takes ~100 s at 0.1 m/s
                "wall_timeout_s": 300.0,
                "recovery": True,
            },
            "sites": [{"name": "site1", "site_id": 1}],
            "cells": [
                {
                    "site": "site1",
                    "map": "global",
                    "goals": "single",
                    "modes": 1,
                    "recovery": [True, False],
                    "trials": 1,
                },
                {"site": "site1", "map": "global", "goals": "single", "modes": 2, "trials": 1},
            ],
        },
        "smoke (built-in)",
    )


def recovery_spec() -> CampaignSpec:
    """Issue 6's recovery must-show on campaign-drawn goals: table1's 13 site-3 single-goal
    trials (same campaign seed and site, so the same seeds, sites and goals), each run
    without and with recovery. Ground-truth localization, so only recovery differs between
    the two runs of a pair; the report's "Recovery pairs" section counts the snag-ended
    no-recovery runs that recovery completes. 1,200 s of sim time (MissionConfig's
    default), not table1's 600 s: a recovered traverse detours (one drove 84 m for a 12 m
    leg, in 1,121 s), and 600 s ended it while it was still driving."""
    return parse_spec(
        {
            "name": "recovery",
            "seed": 2021,
            "seeds": "evaluation",
            "description": "Recovery on and off: table1's site-3 single-goal trials, truth "
                           "localization.",
            "defaults": {
                "size_m": 40.0,
                "localizer": "truth",
                "planner": "abitstar",
                "plan_time_s": 5.0,
                "max_sim_s": 1200.0,
                "wall_timeout_s": 2400.0,
                "recovery": True,
            },
            "sites": [{"name": "site3", "site_id": 3, "leg_m": list(TABLE1_LEG_M)}],
            "cells": [
                {"site": "site3", "map": "global", "goals": "single", "modes": 1,
                 "recovery": [True, False], "trials": 13},
            ],
        },
        "recovery (built-in)",
    )


MODECOST_SITES: list[dict[str, object]] = [
    {"name": "site1", "site_id": 1, "leg_m": list(TABLE1_LEG_M)},
    {"name": "site2", "site_id": 2, "leg_m": list(TABLE1_LEG_M)},
]
MODECOST_DEFAULTS: dict[str, object] = {
    "size_m": 40.0, "localizer": "truth", "planner": "abitstar", "plan_time_s": 5.0,
    "max_sim_s": 600.0, "wall_timeout_s": 900.0, "recovery": True,
}
"""Issue 21's mode-cost campaigns: table1's sites 1 and 2 and legs, ground-truth localization
(only the plan's modes differ between cells; SLAM would triple the CPU of each trial)."""


def modecost_train_spec() -> CampaignSpec:
    """The energy learner's training data (issue 21), on tuning seeds: sites 1 and 2, two
    trials each driven in active suspension throughout and in two modes (fixed 5x: mostly
    locked limbs), so both modes are driven over the terrain the sites offer. 8 trials,
    about 6 min each on the loaded 2-core machine.
    ``rover energy learn --runs <out>`` learns the mode costs from it."""
    cells = [{"site": s, "map": "global", "goals": "single", "modes": m, "trials": 2}
             for s in ("site1", "site2") for m in (1, 2)]
    return parse_spec(
        {"name": "modecost-train", "seed": 21, "seeds": "tuning",
         "description": "Issue 21 training data: sites 1-2, one mode (active) and two "
                        "modes, truth localization, tuning seeds.",
         "defaults": MODECOST_DEFAULTS, "sites": MODECOST_SITES, "cells": cells},
        "modecost-train (built-in)",
    )


def modecost_spec() -> CampaignSpec:
    """Issue 21's comparison on evaluation seeds (table1's campaign seed 2021 and site names,
    so table1's first trials' seeds, maps and goals): sites 1 and 2, each trial driven in one
    mode (active suspension throughout), two modes with the fixed 5x and two modes with
    the learned mode costs. 12 trials. ``rover energy compare --runs <out>`` tabulates it."""
    cells = [{"site": s, "map": "global", "goals": "single", "modes": m, "mode_cost": mc,
              "trials": 2}
             for s in ("site1", "site2") for m, mc in ((1, "fixed"), (2, "fixed"), (2, "learned"))]
    return parse_spec(
        {"name": "modecost", "seed": 2021, "seeds": "evaluation",
         "description": "Issue 21: one mode, two modes fixed 5x, two modes learned; sites "
                        "1-2, truth localization, evaluation seeds.",
         "defaults": MODECOST_DEFAULTS, "sites": MODECOST_SITES, "cells": cells},
        "modecost (built-in)",
    )


BUILTIN_SPECS: Mapping[str, Callable[[], CampaignSpec]] = MappingProxyType(
    {"table1": table1_spec, "recovery": recovery_spec, "smoke": smoke_spec,
     "modecost-train": modecost_train_spec, "modecost": modecost_spec}
)
