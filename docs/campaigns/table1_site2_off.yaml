# Session 10: table1's site-2 cells, recovery OFF, at the arrival-radius fix (same seeds as table1)
name: table1
seed: 2021
seeds: evaluation
description: "table1 site 2 cells, recovery off, re-run at the arrival-radius fix"
defaults:
  size_m: 40.0
  localizer: slam
  planner: abitstar
  plan_time_s: 5.0
  max_sim_s: 600.0
  wall_timeout_s: 900.0
  recovery: true
sites:
  - {name: site1, site_id: 1, leg_m: [6.0, 12.0]}
  - {name: site2, site_id: 2, leg_m: [6.0, 12.0]}
  - {name: site3, site_id: 3, leg_m: [6.0, 12.0]}
cells:
  - {site: site2, map: global, goals: single, modes: 1, trials: 9, recovery: [false]}
  - {site: site2, map: global, goals: single, modes: 2, trials: 3, recovery: [false]}
