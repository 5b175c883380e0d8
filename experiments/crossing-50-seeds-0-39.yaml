# Moving obstacles across the way: the region strategies on forty `crossing` maps at 50 agents, with the
# route (docs/results/robustness.md, "A region out of a moving obstacle's way").
#   swarmshape sweep experiments/crossing-50-seeds-0-39.yaml && python experiments/report_robustness.py experiments/crossing-50-seeds-0-39.parquet
strategies: [ellipse, polygon, split_merge]
agents: [50]
seeds: 40
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
