# Moving obstacles at 6 agents: the region strategies on the ten `crossing` and ten `clutter` maps of
# route-quick-6-seeds-10-19.yaml (docs/results/robustness.md, "The route through moving obstacles").
#   swarmshape sweep experiments/movers-6.yaml && python experiments/report_robustness.py experiments/movers-6.parquet
strategies: [ellipse, polygon, split_merge]
agents: [6]
seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
  clutter: {}
