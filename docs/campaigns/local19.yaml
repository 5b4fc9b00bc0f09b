# Issue 19 item 5, global map vs local-only at site 1 (paper: 57.35 m of rotational distance
# local-only against 1.28-1.36 m with the global map). table1's site-1 settings and seeds
# (campaign seed 2021: replicates 0-1 are table1's own site-1 trials), 6 trials a cell, recovery
# off (the paper's system, an operator clears failures), SLAM localization (a local-only map
# is SLAM's). Trial k of both cells drives the same site and goal (paired).
# NOT RUN in session 8 (the shared machine ran at load 8-14); the command:
#   rover campaign run docs/campaigns/local19.yaml --workers 2 --out runs/local19
#   python scripts/local_vs_global.py runs/local19 --json docs/results/local19.json
name: local19
seed: 2021
seeds: evaluation
description: "Issue 19: site 1 global vs local-only map, 6 paired trials each, recovery off."
defaults:
  size_m: 40.0
  localizer: slam
  planner: abitstar
  plan_time_s: 5.0
  max_sim_s: 600.0
  wall_timeout_s: 1200.0
  recovery: false
sites:
  - {name: site1, site_id: 1, leg_m: [6.0, 12.0]}
cells:
  - {site: site1, map: global, goals: single, modes: 1, trials: 6}
  - {site: site1, map: local, goals: single, modes: 1, trials: 6}
