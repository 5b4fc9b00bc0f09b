# Issue 19 item 5, energy: the paper's ratios site 2 / site 1 (paper 1.93) and two-mode /
# one-mode at site 1 (paper 1.21). Evaluation seeds of the streams campaign/19/site1 and
# campaign/19/site2, 6 trials a cell, recovery off (the paper's system; an operator clears failures), ground-truth localization (energy does not
# depend on the localizer). Small: 16 m sites, 4-8 m legs, 2 s plans, so that 18 trials run
# on a shared 2-core machine (table1's 40 m sites took ~10 min a trial at load 14). Trial k
# of both site-1 cells drives the same site and goal (a paired comparison).
# Command (docs/benchmarks.md):
#   rover campaign run docs/campaigns/energy19.yaml --workers 1 --out runs/energy19
#   python scripts/energy_breakdown.py runs/energy19
name: energy19
seed: 19
seeds: evaluation
description: "Issue 19 energy ratios: site 1 one-mode (active) and two-mode, site 2 one-mode; truth localizer."
defaults:
  size_m: 16.0
  localizer: truth
  planner: abitstar
  plan_time_s: 2.0
  max_sim_s: 300.0
  wall_timeout_s: 1200.0
  recovery: false
sites:
  - {name: site1, site_id: 1, leg_m: [4.0, 8.0]}
  - {name: site2, site_id: 2, leg_m: [4.0, 8.0]}
cells:
  - {site: site1, map: global, goals: single, modes: 1, trials: 6}
  - {site: site1, map: global, goals: single, modes: 2, trials: 6}
  - {site: site2, map: global, goals: single, modes: 1, trials: 6}
