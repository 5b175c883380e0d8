# Moving obstacles across the way at 20 agents: the region strategies on the ten `crossing` maps of
# route-quick-seeds-10-19.yaml (docs/results/robustness.md, "A region out of a moving obstacle's way").
#   swarmshape sweep experiments/crossing-20-seeds-10-19.yaml && python experiments/report_robustness.py experiments/crossing-20-seeds-10-19.parquet
strategies: [ellipse, polygon, split_merge]
agents: [20]
seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
