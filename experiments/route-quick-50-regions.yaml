# The region strategies after the centre slide (docs/results/robustness.md, "A region's centre slides round"):
# ellipse, polygon and split_merge x every map family x 50 agents x 3 maps (map seed = run seed), with the route.
#   swarmshape sweep experiments/route-quick-50-regions.yaml && python experiments/report_robustness.py experiments/route-quick-50-regions.parquet
strategies: [ellipse, polygon, split_merge]
agents: [50]
seeds: 3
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
