# Issue 19 item 5, energy: the paper's ratios site 2 / site 1 (paper 1.93) and two-mode /
# one-mode at site 1 (paper 1.21). table1's seeds, sites, goal legs and settings (campaign
# seed 2021, evaluation seeds, 40 m sites, 6-12 m legs, 5 s plans, recovery on), 6 trials a
# cell, with ground-truth localization: energy does not depend on the localizer, and it
# keeps the run to ~1 CPU-minute a trial. Trial k of both site-1 cells drives the same site
# and goal (a paired comparison). Command (docs/benchmarks.md):
#   rover campaign run docs/campaigns/energy19.yaml --workers 1 --out runs/energy19
#   python scripts/energy_breakdown.py runs/energy19
name: energy19
seed: 2021
seeds: evaluation
description: "Issue 19 energy ratios: site 1 one-mode (active) and two-mode, site 2 one-mode; truth localizer."
defaults:
  size_m: 40.0
  localizer: truth
  planner: abitstar
  plan_time_s: 5.0
  max_sim_s: 600.0
  wall_timeout_s: 900.0
  recovery: true
sites:
  - {name: site1, site_id: 1, leg_m: [6.0, 12.0]}
  - {name: site2, site_id: 2, leg_m: [6.0, 12.0]}
cells:
  - {site: site1, map: global, goals: single, modes: 1, trials: 6}
  - {site: site1, map: global, goals: single, modes: 2, trials: 6}
  - {site: site2, map: global, goals: single, modes: 1, trials: 6}
