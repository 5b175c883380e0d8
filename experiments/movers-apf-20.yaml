# Moving obstacles and `apf` at 20 agents: the `crossing` and `clutter` maps of route-quick-apf-seeds-10-19.yaml
# (docs/results/robustness.md, "The route through moving obstacles").
#   swarmshape sweep experiments/movers-apf-20.yaml && python experiments/report_robustness.py experiments/movers-apf-20.parquet
strategies: [apf]
agents: [20]
seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
  clutter: {}
