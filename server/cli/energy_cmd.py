"""``rover energy``: learn the mode costs from the rover's own energy, and compare (issue 21).

    rover energy learn --runs DIR [DIR ...] --out FILE [--figure PNG]
    rover energy compare --out DIR [--model FILE] [--no-run] [--also DIR ...] [--workers N]

``learn`` reads the finished trials of campaign folders (tuning seeds: the ``modecost-train``
campaign), learns energy per metre by mode and terrain class and writes the model JSON with
its provenance (and the figure). ``compare`` runs the ``modecost`` campaign (evaluation
seeds; resumes a partly run folder) with the learned cells reading ``--model`` (default: the
committed model, ``server.mission.mode_costs``), then writes DIR/compare.json and
DIR/compare.md: energy per metre (eq. 2) and completion per site and configuration.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from server.autonomy.energy_model import ModeCostModel
from server.autonomy.rover_spec import DEFAULT_SPEC
from server.campaign.builtin import modecost_spec
from server.campaign.energy_figure import plot_mode_costs
from server.campaign.energy_runs import compare, compare_markdown, learn_from_campaigns
from server.campaign.mission_trial import run_trial
from server.campaign.runner import make_backend, run_campaign
from server.mission.mode_costs import MODEL_ENV, mode_cost_model_path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("energy", help="learn mode costs from logged energy; compare")
    sub = p.add_subparsers(dest="energy_command", required=True)
    learn = sub.add_parser("learn", help="learn energy per metre by mode and terrain class")
    learn.add_argument("--runs", type=Path, nargs="+", required=True,
                       help="campaign folders (tuning seeds), e.g. from `rover campaign run "
                            "modecost-train`")
    learn.add_argument("--out", type=Path, required=True, help="the model JSON to write")
    learn.add_argument("--figure", type=Path, default=None, help="also write this PNG")
    learn.set_defaults(func=_learn)
    cmp = sub.add_parser("compare", help="one mode vs two modes fixed vs learned, evaluation seeds")
    cmp.add_argument("--out", type=Path, required=True, help="campaign folder (run or resumed)")
    cmp.add_argument("--model", type=Path, default=None,
                     help=f"learned model for the learned cells (default ${MODEL_ENV} or the "
                          "committed model)")
    cmp.add_argument("--no-run", action="store_true", help="only tabulate what DIR holds")
    cmp.add_argument("--also", type=Path, nargs="*", default=[],
                     help="more folders holding other cells of the same campaign, tabulated too")
    cmp.add_argument("--workers", type=int, default=1, help="trials at once (default 1)")
    cmp.set_defaults(func=_compare)


def _learn(args: argparse.Namespace) -> int:
    model = learn_from_campaigns(args.runs, args.command_line)
    model.save(args.out)
    out = {"model": str(args.out), "overall_j_per_m": dict(zip(("passive", "active"),
                                                                model.overall_j_per_m, strict=True)),
           "thresholds": model.thresholds, "runs": len(model.provenance.get("runs", [])),
           "classes": [{"class": c.name, "passive_j_per_m": round(c.passive_j_per_m, 1),
                        "active_j_per_m": round(c.active_j_per_m, 1),
                        "levels": [c.passive_level, c.active_level]} for c in model.classes]}
    if args.figure is not None:
        out["figure"] = str(plot_mode_costs(model, DEFAULT_SPEC.active_suspension_cost_weight,
                                            args.figure))
    print(json.dumps(out, indent=2))
    return 0


def _compare(args: argparse.Namespace) -> int:
    if args.model is not None:
        os.environ[MODEL_ENV] = str(args.model.resolve())  # the trial processes inherit it
    ModeCostModel.load(mode_cost_model_path())  # a bad model fails now, not in each trial
    if not args.no_run:
        run_campaign(modecost_spec(), args.out, run_trial, make_backend(args.workers, None, "spawn"),
                     progress=False, command=args.command_line)
    table = compare(args.out, *args.also)
    table["model"] = str(mode_cost_model_path())
    out = Path(args.out)
    (out / "compare.json").write_text(json.dumps(table, indent=2) + "\n")
    (out / "compare.md").write_text(compare_markdown(table))
    print(compare_markdown(table))
    return 0
