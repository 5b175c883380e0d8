# The route on generated maps no earlier sweep ran at 6 agents (docs/results/robustness.md): every strategy,
# every map family x 6 agents x map seeds 10-19 (route-quick-6.yaml runs seeds 0-4).
#   swarmshape sweep experiments/route-quick-6-seeds-10-19.yaml && python experiments/report_robustness.py experiments/route-quick-6-seeds-10-19.parquet
strategies: [ellipse, polygon, split_merge, apf]
agents: [6]
seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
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
