# The route on generated maps, five more maps per family (docs/results/robustness.md): ellipse, polygon and apf,
# every map family x 20 agents x map seeds 5-9 (route-quick.yaml runs seeds 0-4; route-split-merge-10.yaml
# runs split_merge on seeds 0-9).
#   swarmshape sweep experiments/route-quick-seeds-5-9.yaml && python experiments/report_robustness.py experiments/route-quick-seeds-5-9.parquet
strategies: [ellipse, polygon, apf]
agents: [20]
seeds: [5, 6, 7, 8, 9]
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
