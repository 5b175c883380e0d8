# Moving obstacles wandering through a static field: the region strategies on ten `clutter` maps at 20 and
# 50 agents, with the route (docs/results/robustness.md, "A region out of a moving obstacle's way").
#   swarmshape sweep experiments/clutter-20-50.yaml && python experiments/report_robustness.py experiments/clutter-20-50.parquet
strategies: [ellipse, polygon, split_merge]
agents: [20, 50]
seeds: 10
workers: 2
set: {run.record_every: 10}
maps:
  clutter: {}
