# Robustness on generated maps nobody tuned for (docs/results/robustness.md):
# every strategy x every map family x swarm sizes 6, 20, 50, 200 x 10 maps (the quick variant of robustness.yaml) (map seed = run seed).
#   swarmshape sweep experiments/robustness-quick.yaml && python experiments/report_robustness.py experiments/robustness-quick.parquet
# 1,280 runs, seeds outermost: stop it any time and the table is balanced; run it again to go on.
strategies: [ellipse, polygon, split_merge, apf]
agents: [6, 20, 50, 200]
seeds: 10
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
