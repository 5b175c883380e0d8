# The route on generated maps no earlier sweep ran at 50 agents (docs/results/robustness.md): every
# strategy (apf with fixed gains), every map family x 50 agents x map seeds 8-12 (route-quick-50.yaml runs seeds 0-2).
#   swarmshape sweep experiments/route-quick-50-seeds-8-12.yaml && python experiments/report_robustness.py experiments/route-quick-50-seeds-8-12.parquet
strategies: [ellipse, polygon, split_merge, apf]
agents: [50]
seeds: [8, 9, 10, 11, 12]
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
