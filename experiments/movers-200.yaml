# Moving obstacles at 200 agents: the region strategies on three `crossing` and three `clutter` maps, with
# the route (docs/results/robustness.md, "A region out of a moving obstacle's way").
#   swarmshape sweep experiments/movers-200.yaml && python experiments/report_robustness.py experiments/movers-200.parquet
strategies: [ellipse, polygon, split_merge]
agents: [200]
seeds: 3
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
  clutter: {}
