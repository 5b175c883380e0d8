# Tuned apf (Chapter 3's gain tuning, tuner: pso, its default settings) with the route, on generated maps:
# every map family x 50 agents x 5 maps (map seeds 3-7, those of route-quick-50-apf-seeds-3-7.yaml's fixed gains)
# (docs/results/robustness.md, "Tuned apf").
#   swarmshape sweep experiments/route-quick-50-apf-tuned.yaml && python experiments/report_robustness.py experiments/route-quick-50-apf-tuned.parquet
strategies: [apf]
params: {tuner: pso}
agents: [50]
seeds: [3, 4, 5, 6, 7]
workers: 2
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
