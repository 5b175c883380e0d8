# ellipse and polygon at 50 agents on every family, map seeds 8-12 (docs/results/robustness.md,
# "A region's room: an easy squeeze"):
#   swarmshape sweep experiments/route-quick-50-seeds-8-12-regions.yaml --out F.parquet
strategies: [ellipse, polygon]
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
