# The region strategies at 200 agents, every map family, map seeds 0 and 1 (docs/results/robustness.md,
# "A region's route keeps the region's radius from walls"): 48 runs, about 7 minutes here.
#   swarmshape sweep experiments/regions-200-seeds-0-1.yaml && python experiments/report_robustness.py experiments/regions-200-seeds-0-1.parquet
strategies: [ellipse, polygon, split_merge]
agents: [200]
seeds: [0, 1]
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
