# Robustness on generated maps nobody tuned for (docs/results/robustness.md):
# every strategy x every map family x swarm sizes 6, 20, 50, 200 x 100 maps (map seed = run seed).
#   swarmshape sweep experiments/robustness.yaml && python experiments/report_robustness.py experiments/robustness.parquet
# 12,800 runs: hours on two cores (resumable: run it again to continue where it stopped).
strategies: [ellipse, polygon, split_merge, apf]
agents: [6, 20, 50, 200]
seeds: 100
workers: 2
# the outcome (success, contacts, mission time) is judged every step; the per-frame
# metrics (lambda_min, densities) are recorded every 10th step (0.5 s)
set: {run.record_every: 10}
maps:
  funnel: {}
  bend: {}
  field: {}
  rooms: {}
  fork: {family: fork, params: {targets: each}}
  fork-one: {family: fork, params: {targets: one}}
  crossing: {}
  clutter: {}
